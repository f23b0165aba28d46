// platform/dbc/qfusion.dbc against the codec. This test carries its own
// small DBC reader (BO_, SG_ with
// multiplexing, VAL_): it checks the file's structure (ids, DLC 8, signals in
// bounds, no overlaps within a multiplex group, a CRC signal on every frame,
// m0..m3) and decodes frames made by the Encoder with the DBC's own start
// bits, lengths, signs and scalings, comparing with the values the codec
// put in. (tests/platform/dbc_canmatrix.py checks the DBC with canmatrix, an
// independent reader.)
#include <catch2/catch.hpp>

#include <bitset>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "qfusion/protocol/can_codec.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;
namespace core = qfusion::core;

namespace {

struct Signal {
  std::string name;
  int mux = -1;           // -1: not multiplexed; >= 0: mN
  bool multiplexor = false;
  int start = 0, length = 0;
  bool little_endian = true, is_signed = false;
  double factor = 1.0, offset = 0.0, min = 0.0, max = 0.0;
  std::string unit;
  std::map<std::int64_t, std::string> values;
};

struct Message {
  std::uint32_t id = 0;
  std::string name;
  int dlc = 0;
  std::vector<Signal> signals;
  const Signal* find(const std::string& n) const {
    for (const auto& s : signals) {
      if (s.name == n) return &s;
    }
    return nullptr;
  }
};

struct Dbc {
  std::map<std::uint32_t, Message> messages;
  std::vector<std::string> errors;
  std::map<std::string, std::map<std::int64_t, std::string>> tables;
};

Dbc load(const std::string& path) {
  Dbc dbc;
  std::ifstream in(path);
  REQUIRE(in);
  std::string line;
  Message* cur = nullptr;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    std::istringstream ls(line);
    std::string kw;
    ls >> kw;
    if (kw == "BO_") {
      Message m;
      std::string name;
      char colon = 0;
      ls >> m.id >> name >> m.dlc;
      if (!name.empty() && name.back() == ':') name.pop_back(); else ls >> colon;
      m.name = name;
      dbc.messages[m.id] = m;
      cur = &dbc.messages[m.id];
    } else if (kw == "SG_") {
      if (cur == nullptr) {
        dbc.errors.push_back("line " + std::to_string(n) + ": SG_ outside BO_");
        continue;
      }
      Signal s;
      std::string tok;
      ls >> s.name >> tok;
      if (tok == "M") {
        s.multiplexor = true;
        ls >> tok;
      } else if (tok.size() > 1 && tok[0] == 'm') {
        s.mux = std::stoi(tok.substr(1));
        ls >> tok;
      }
      if (tok != ":") {
        dbc.errors.push_back("line " + std::to_string(n) + ": expected ':'");
        continue;
      }
      std::string layout, scale, range;
      ls >> layout >> scale >> range;
      // start|len@1+
      const auto bar = layout.find('|'), at = layout.find('@');
      s.start = std::stoi(layout.substr(0, bar));
      s.length = std::stoi(layout.substr(bar + 1, at - bar - 1));
      s.little_endian = layout[at + 1] == '1';
      s.is_signed = layout[at + 2] == '-';
      // (factor,offset)
      const auto comma = scale.find(',');
      s.factor = std::stod(scale.substr(1, comma - 1));
      s.offset = std::stod(scale.substr(comma + 1, scale.size() - comma - 2));
      const auto rb = range.find('|');
      s.min = std::stod(range.substr(1, rb - 1));
      s.max = std::stod(range.substr(rb + 1, range.size() - rb - 2));
      const auto q1 = line.find('"'), q2 = line.find('"', q1 + 1);
      s.unit = line.substr(q1 + 1, q2 - q1 - 1);
      cur->signals.push_back(s);
    } else if ((kw == "VAL_" || kw == "VAL_TABLE_") && line.find(';') != std::string::npos) {  // not NS_ list
      std::uint32_t id = 0;
      std::string sig;
      if (kw == "VAL_") ls >> id;
      ls >> sig;
      std::map<std::int64_t, std::string> vals;
      std::string rest;
      std::getline(ls, rest);
      std::istringstream rs(rest);
      for (;;) {
        std::string v;
        rs >> v;
        if (v.empty() || v == ";") break;
        rs >> std::ws;
        std::string label;
        std::getline(rs, label, '"');
        std::getline(rs, label, '"');
        vals[std::stoll(v)] = label;
      }
      if (kw == "VAL_TABLE_") {
        dbc.tables[sig] = vals;
      } else {
        auto it = dbc.messages.find(id);
        bool found = false;
        if (it != dbc.messages.end()) {
          for (auto& s : it->second.signals) {
            if (s.name == sig) {
              s.values = vals;
              found = true;
            }
          }
        }
        if (!found) dbc.errors.push_back("line " + std::to_string(n) + ": VAL_ for unknown signal " + sig);
      }
      cur = nullptr;
    } else if (kw.empty() || kw.rfind("CM_", 0) == 0 || kw.rfind("BA_", 0) == 0) {
      if (!kw.empty()) cur = nullptr;
    }
  }
  return dbc;
}

std::int64_t raw(const Signal& s, const CanFrame& f) {
  // Little-endian bit numbering over all 64 bytes (FD frames).
  std::uint64_t v = 0;
  for (int b = 0; b < s.length && b < 64; ++b) {
    const int bit = s.start + b;
    if (bit >= 0 && bit < 8 * kCanFdMaxLen && ((f.data[bit / 8] >> (bit % 8)) & 1) != 0) v |= 1ULL << b;
  }
  if (s.is_signed && ((v >> (s.length - 1)) & 1) != 0) {
    return static_cast<std::int64_t>(v) - (static_cast<std::int64_t>(1) << s.length);
  }
  return static_cast<std::int64_t>(v);
}

double phys(const Signal& s, const CanFrame& f) { return static_cast<double>(raw(s, f)) * s.factor + s.offset; }

// Decodes the signals of a frame that apply (mux selected by the multiplexor).
std::map<std::string, double> decode(const Message& m, const CanFrame& f) {
  std::map<std::string, double> out;
  int mux = -1;
  for (const auto& s : m.signals) {
    if (s.multiplexor) mux = static_cast<int>(raw(s, f));
  }
  for (const auto& s : m.signals) {
    if (s.mux >= 0 && s.mux != mux) continue;
    out[s.name] = phys(s, f);
  }
  return out;
}

const Dbc& dbc() {
  static const Dbc d = load(QFUSION_DBC_FILE);
  return d;
}

bool close(double a, double b, double tol) { return std::fabs(a - b) <= tol; }

}  // namespace

TEST_CASE("DBC structure") {
  const Dbc& d = dbc();
  for (const auto& e : d.errors) UNSCOPED_INFO(e);
  CHECK(d.errors.empty());
  const FrameIds ids{};
  for (std::uint32_t id :
       {ids.classical, ids.classical_batch, ids.readout[0], ids.readout[1], ids.fused, ids.status, ids.navigation,
        ids.nav_reset}) {
    INFO("id " << id);
    REQUIRE(d.messages.count(id) == 1);
  }
  CHECK(d.messages.size() == 8);
  for (const auto& [id, m] : d.messages) {
    INFO(m.name);
    // The batch message is the 8-sample layout (48 bytes); the others classic, 8 bytes.
    CHECK(m.dlc == (id == ids.classical_batch ? batch_frame_length(8) : 8));
    const Signal* crc = m.find("Crc");
    REQUIRE(crc != nullptr);
    CHECK(crc->start == 8 * m.dlc - 8);
    CHECK(crc->length == 8);
    // Bounds and overlaps: per multiplex group (plain signals belong to all).
    using Bits = std::bitset<8 * kCanFdMaxLen>;
    std::map<int, Bits> used;  // mux -> bits
    Bits plain;
    for (const auto& s : m.signals) {
      INFO(s.name);
      CHECK(s.little_endian);
      CHECK(s.length >= 1);
      CHECK(s.length <= 64);
      CHECK(s.start + s.length <= 8 * m.dlc);
      Bits bits;
      for (int b = s.start; b < s.start + s.length && b < 8 * kCanFdMaxLen; ++b) bits.set(static_cast<std::size_t>(b));
      if (s.mux < 0) {
        CHECK((plain & bits).none());
        plain |= bits;
      } else {
        CHECK((used[s.mux] & bits).none());
        used[s.mux] |= bits;
      }
      CHECK(s.min <= s.max);
    }
    for (const auto& [mx, bits] : used) CHECK((bits & plain).none());
    if (id == ids.status) {
      CHECK(used.size() == 4);
      for (int k = 0; k < 4; ++k) CHECK(used.count(k) == 1);
      const Signal* mux = m.find("StatusMux");
      REQUIRE(mux != nullptr);
      CHECK(mux->multiplexor);
      CHECK(mux->values.size() == 4);
      const Signal* dec = m.find("Decision");
      REQUIRE(dec != nullptr);
      CHECK(dec->values.size() == static_cast<std::size_t>(hal::ShotDecision::kCount));
      CHECK(dec->values.at(0) == "Accepted");
      CHECK(dec->values.at(9) == "MissingReadout");
    }
  }
  REQUIRE(d.tables.count("QF_RejectReason") == 1);
  const auto& rr = d.tables.at("QF_RejectReason");
  CHECK(rr.size() == static_cast<std::size_t>(kRejectCount));
  CHECK(rr.at(static_cast<int>(Reject::BadCrc)) == "BadCrc");
  CHECK(rr.at(static_cast<int>(Reject::BadCounter)) == "BadCounter");
}

TEST_CASE("DBC decodes the encoder's input frames") {
  const Dbc& d = dbc();
  const FrameIds ids{};
  Encoder enc(ids);
  Decoder dec(ids);
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> ua(-2000.0, 2000.0), us(-2.0, 2.0), un(0.0, 70000.0);
  const Message& mc = d.messages.at(ids.classical);
  const Signal* accel_sig = mc.find("Accel");
  REQUIRE(accel_sig != nullptr);
  for (int i = 0; i < 2000; ++i) {
    hal::ClassicalSample s;
    s.accel = ua(rng);
    s.seq = static_cast<std::uint32_t>(i * 37);
    s.status = static_cast<std::uint8_t>(i & 7);
    const CanFrame f = enc.classical(s);
    const auto v = decode(mc, f);
    CHECK(close(v.at("Accel"), std::round(s.accel * 1e6) * 1e-6, 1e-9));
    CHECK(v.at("Accel") >= accel_sig->min - 1e-9);
    CHECK(v.at("Accel") <= accel_sig->max + 1e-9);
    CHECK(v.at("SampleCounter") == static_cast<double>(s.seq & 0xFFFF));
    CHECK(v.at("StatusSaturated") == static_cast<double>(s.status & 1));
    CHECK(v.at("StatusSelfTestFail") == static_cast<double>((s.status >> 1) & 1));
    CHECK(v.at("StatusOverTemp") == static_cast<double>((s.status >> 2) & 1));
    CHECK(v.at("Crc") == static_cast<double>(f.data[7]));
  }
  for (int ch = 0; ch < 2; ++ch) {
    const Message& mr = d.messages.at(ids.readout[ch]);
    for (int i = 0; i < 2000; ++i) {
      hal::ShotReadout r;
      r.signal = us(rng);
      r.atoms = un(rng);
      r.seq = static_cast<std::uint32_t>(i);
      r.channel = static_cast<std::uint8_t>(ch);
      const CanFrame f = enc.readout(r);
      hal::InputEvent ev;
      REQUIRE(dec.decode(f, 0, hal::TimeSource::Kernel, r.seq, ev) == Reject::None);
      const auto v = decode(mr, f);
      CHECK(v.at("Signal") == ev.readout.signal);  // same scaling, exactly
      CHECK(v.at("Atoms") == ev.readout.atoms);
      CHECK(v.at("ShotCounter") == static_cast<double>(r.seq & 0xFF));
      CHECK(v.at("Channel") == static_cast<double>(ch));
    }
  }
  // Not-available codes are named in the DBC.
  hal::ClassicalSample nan_sample;
  nan_sample.accel = std::nan("");
  CHECK(accel_sig->values.at(raw(*accel_sig, enc.classical(nan_sample))) == "NotAvailable");
}

TEST_CASE("DBC decodes the encoder's batch frames") {
  const Dbc& d = dbc();
  const FrameIds ids{};
  Encoder enc(ids);
  Decoder dec(ids, 250'000);
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> ua(-2000.0, 2000.0);
  const Message& mb = d.messages.at(ids.classical_batch);
  std::uint32_t seq = 65000;  // through the 16-bit wrap
  for (int k = 0; k < 500; ++k) {
    hal::ClassicalSample s[8];
    for (int i = 0; i < 8; ++i) {
      s[i].accel = (k % 50 == 7 && i == 3) ? std::nan("") : ua(rng);
      s[i].seq = seq + static_cast<std::uint32_t>(i);
      s[i].status = static_cast<std::uint8_t>(rng() & 7);
    }
    const auto age = static_cast<std::uint32_t>(rng() % 70000);
    CanFrame f;
    REQUIRE(enc.classical_batch(s, 8, age, f));
    REQUIRE(static_cast<int>(f.dlc) == mb.dlc);
    hal::InputEvent ev[kMaxFrameEvents];
    int n = 0;
    REQUIRE(dec.decode(f, 1'000'000'000, hal::TimeSource::Kernel, 0, ev, n) == Reject::None);
    REQUIRE(n == 8);
    const auto v = decode(mb, f);
    CHECK(v.at("SampleCounter") == static_cast<double>(seq & 0xFFFF));
    CHECK(v.at("Count") == 8.0);
    CHECK(v.at("LastSampleAge") == static_cast<double>(age > 65535 ? 65535 : age));
    CHECK(v.at("Crc") == static_cast<double>(f.data[f.dlc - 1]));
    for (int i = 0; i < 8; ++i) {
      INFO("record " << i);
      const std::string a = "Accel" + std::to_string(i), st = "Status" + std::to_string(i);
      const Signal* sig = mb.find(a);
      REQUIRE(sig != nullptr);
      if (std::isnan(ev[i].classical.accel)) {
        CHECK(sig->values.at(raw(*sig, f)) == "NotAvailable");
      } else {
        CHECK(close(v.at(a), ev[i].classical.accel, 1e-9));
      }
      CHECK(v.at(st + "Saturated") == static_cast<double>(ev[i].classical.status & 1));
      CHECK(v.at(st + "SelfTestFail") == static_cast<double>((ev[i].classical.status >> 1) & 1));
      CHECK(v.at(st + "OverTemp") == static_cast<double>((ev[i].classical.status >> 2) & 1));
    }
    seq += 8;
  }
  // The DBC marks the frame as CAN FD with bit rate switch (VFrameFormat, CANFD_BRS).
  std::ifstream in(QFUSION_DBC_FILE);
  std::ostringstream all;
  all << in.rdbuf();
  const std::string text = all.str();
  CHECK(text.find("BA_ \"VFrameFormat\" BO_ 257 14;") != std::string::npos);
  CHECK(text.find("BA_ \"CANFD_BRS\" BO_ 257 1;") != std::string::npos);
  CHECK(text.find("\"StandardCAN\",\"ExtendedCAN\",\"reserved\"") != std::string::npos);
}

TEST_CASE("DBC decodes the encoder's output frames") {
  const Dbc& d = dbc();
  const FrameIds ids{};
  Encoder enc(ids);
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> ua(-2100.0, 2100.0), usig(0.0, 5e-3);
  const Message& mf = d.messages.at(ids.fused);
  const char* flag_names[] = {"FlagBiasConverged", "FlagNoQuantumAiding", "FlagClassicalSaturated",
                              "FlagClassicalGap",  "FlagHeld",            "FlagScaleFactorEstimated",
                              "FlagReacquiring",   "FlagClassicalSuspect"};
  const std::uint16_t flag_bits[] = {hal::fused_flags::kBiasConverged,   hal::fused_flags::kNoQuantumAiding,
                                     hal::fused_flags::kClassicalSaturated, hal::fused_flags::kClassicalGap,
                                     hal::fused_flags::kHeld,             hal::fused_flags::kScaleFactorEstimated,
                                     hal::fused_flags::kReacquiring,      hal::fused_flags::kClassicalSuspect};
  for (int i = 0; i < 2000; ++i) {
    hal::FusedOutput o;
    o.accel = ua(rng);
    o.accel_sigma = usig(rng);
    o.flags = static_cast<std::uint16_t>(rng() & 0xFF);
    const CanFrame f = enc.fused(o);
    hal::FusedOutput back;
    REQUIRE(decode_fused(f, ids, back));
    const auto v = decode(mf, f);
    CHECK(close(v.at("FusedAccel"), back.accel, 1e-9));
    CHECK(close(v.at("FusedAccelSigma"), back.accel_sigma, 1e-12));
    CHECK(v.at("FusedCounter") == static_cast<double>(back.seq));
    for (int k = 0; k < 8; ++k) CHECK(v.at(flag_names[k]) == ((o.flags & flag_bits[k]) ? 1.0 : 0.0));
  }

  const Message& ms = d.messages.at(ids.status);
  const char* health_names[] = {"HealthCanErrorWarning", "HealthCanErrorPassive", "HealthCanBusOff",
                                "HealthCanRestarted",    "HealthCanRxOverflow",   "HealthGpioOverflow",
                                "HealthDecodeRejects",   "HealthClockDegraded",   "HealthRealtimeDegraded",
                                "HealthLogOverflow",     "HealthWatchdog",        "HealthEngineUnconfigured"};
  const std::uint16_t health_bits[] = {
      health_flags::kCanErrorWarning, health_flags::kCanErrorPassive, health_flags::kCanBusOff,
      health_flags::kCanRestarted,    health_flags::kCanRxOverflow,   health_flags::kGpioOverflow,
      health_flags::kDecodeRejects,   health_flags::kClockDegraded,   health_flags::kRealtimeDegraded,
      health_flags::kLogOverflow,     health_flags::kWatchdog,        health_flags::kEngineUnconfigured};
  std::uniform_real_distribution<double> ub(-2.0, 2.0), usf(-0.08, 0.08), ubs(0.0, 0.016);
  for (int i = 0; i < 1000; ++i) {
    hal::ShotStatus st;
    st.decision = static_cast<hal::ShotDecision>(i % 10);
    st.branch = static_cast<std::int8_t>(i % 3 - 1);
    st.channel_mask = static_cast<std::uint8_t>(i & 3);
    st.fringe = static_cast<std::int32_t>(rng() % 2000001) - 1000000;
    st.p_wrong = std::pow(10.0, -static_cast<double>(i % 50) * 0.7);
    st.margin = static_cast<double>(i % 300) * 0.37;
    st.bias = ub(rng);
    st.scale_factor = usf(rng);
    st.bias_sigma = ubs(rng);
    core::EngineCounters c;
    c.classical_seq_gaps = static_cast<std::uint64_t>(i) * 101;
    c.trigger_glitches = static_cast<std::uint64_t>(i);
    c.readouts_late = static_cast<std::uint64_t>(i) * 3;
    c.shots[2] = static_cast<std::uint64_t>(i) * 7;
    const auto health = static_cast<std::uint16_t>(rng() & 0x0FFF);
    CanFrame fr[Encoder::kStatusFrames];
    REQUIRE(enc.status(st, c, health, fr) == 4);
    StatusReadback b;
    REQUIRE(decode_status(fr, ids, b));
    std::map<std::string, double> v;
    for (int k = 0; k < 4; ++k) {
      const auto part = decode(ms, fr[k]);
      CHECK(part.at("StatusMux") == static_cast<double>(k));
      CHECK(part.at("StatusCounter") == static_cast<double>(b.counter));
      for (const auto& [name, value] : part) v[name] = value;
    }
    CHECK(v.at("Fringe") == static_cast<double>(b.fringe));
    CHECK(v.at("Decision") == static_cast<double>(static_cast<int>(b.decision)));
    CHECK(v.at("Branch") == static_cast<double>(b.branch));
    CHECK(v.at("ChannelMask") == static_cast<double>(b.channel_mask));
    if (b.p_wrong > 0.0) CHECK(close(std::pow(10.0, -v.at("PWrongNegLog10")), b.p_wrong, 1e-12 * b.p_wrong + 1e-300));
    CHECK(v.at("Margin") == b.margin);
    CHECK(close(v.at("Bias"), b.bias, 1e-15));
    CHECK(close(v.at("BiasSigma"), b.bias_sigma, 1e-15));
    CHECK(close(v.at("ScaleFactor"), b.scale_factor, 1e-16));
    CHECK(v.at("ClassicalFaults") == static_cast<double>(b.classical_faults));
    CHECK(v.at("ShotsRejected") == static_cast<double>(b.shots_rejected));
    CHECK(v.at("TriggerFaults") == static_cast<double>(b.trigger_faults));
    CHECK(v.at("ReadoutFaults") == static_cast<double>(b.readout_faults));
    for (int k = 0; k < 12; ++k) CHECK(v.at(health_names[k]) == ((health & health_bits[k]) ? 1.0 : 0.0));
  }
}
