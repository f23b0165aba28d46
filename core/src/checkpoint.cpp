#include "qfusion/core/checkpoint.hpp"

#include "checkpoint_values.hpp"

#include <cstring>
#include <limits>

#include "qfusion/core/dmath.hpp"
#include "qfusion/core/filter_state.hpp"
#include "qfusion/core/fringe_tracker.hpp"
#include "qfusion/core/limits.hpp"

namespace qfusion::core {
namespace {

constexpr std::uint8_t kMagic[8] = {'Q', 'F', 'C', 'K', 'P', 'T', '\r', '\n'};

// Little-endian field writer over a caller's buffer (bounds known up front).
class Out {
 public:
  explicit Out(std::uint8_t* p) : p_(p) {}
  void u(std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) p_[n_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void u8(std::uint8_t v) { u(v, 1); }
  void u32(std::uint32_t v) { u(v, 4); }
  void u64(std::uint64_t v) { u(v, 8); }
  void i32(std::int32_t v) { u(static_cast<std::uint32_t>(v), 4); }
  void i64(std::int64_t v) { u(static_cast<std::uint64_t>(v), 8); }
  void f64(double v) {
    std::uint64_t b = 0;
    std::memcpy(&b, &v, sizeof b);
    u64(b);
  }
  std::size_t size() const { return n_; }

 private:
  std::uint8_t* p_;
  std::size_t n_ = 0;
};

class In {
 public:
  explicit In(const std::uint8_t* p) : p_(p) {}
  std::uint64_t u(int bytes) {
    std::uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint64_t>(p_[n_++]) << (8 * i);
    return v;
  }
  std::uint8_t u8() { return static_cast<std::uint8_t>(u(1)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(u(4)); }
  std::uint64_t u64() { return u(8); }
  std::int32_t i32() { return static_cast<std::int32_t>(u32()); }
  std::int64_t i64() { return static_cast<std::int64_t>(u64()); }
  double f64() {
    const std::uint64_t b = u64();
    double v = 0.0;
    std::memcpy(&v, &b, sizeof v);
    return v;
  }
  std::size_t size() const { return n_; }

 private:
  const std::uint8_t* p_;
  std::size_t n_ = 0;
};

// One field list for both directions, so the two cannot drift apart.
template <class Io, class Snap>
void fields(Io& io, Snap& s) {
  io(s.wall_ns);
  io(s.engine_t_ns);
  io(s.sequence);
  io(s.identity.mode);
  io(s.identity.estimate_scale_factor);
  io(s.identity.estimate_fringe);
  io(s.identity.channels);
  io(s.identity.half_interrogation_s);
  io(s.identity.wavelength_m);
  io(s.config_hash);
  for (auto& v : s.x) io(v);
  for (auto& v : s.P) io(v);
  io(s.filter_started);
  io(s.filter_t_ns);
  io(s.have_accepted_shot);
  io(s.last_accepted_t_ns);
  io(s.last_fringe);
  io(s.shots_accepted);
  for (auto& f : s.fringe) {
    for (auto& v : f.x) io(v);
    for (auto& v : f.P) io(v);
    io(f.started);
    io(f.outlier_run);
    io(f.t_s);
    io(f.offset);
    io(f.contrast);
    io(f.var_offset);
    io(f.var_contrast);
    io(f.cov);
  }
  io(s.phase_n);
  io(s.phase_cos);
  io(s.phase_sin);
  const auto jitter = [&io](auto& j) {
    io(j.n);
    io(j.mean_s);
    io(j.var_s2);
    io(j.skip_next);
  };
  jitter(s.classical_jitter);
  jitter(s.trigger_jitter);
  auto& w = s.smoother;
  io(w.q);
  io(w.fwd_have);
  io(w.fwd_t_ns);
  io(w.fwd_n);
  io(w.fwd_a);
  io(w.fwd_j);
  io(w.fwd_nis);
  io(w.dyn_blocks);
  io(w.dyn_q);
  io(w.dyn_count);
  io(w.dyn_sum);
  io(w.dyn_means);
  io(w.dyn_m0);
  io(w.dyn_m1);
  io(w.dyn_have_t);
  io(w.dyn_last_t_ns);
  io(s.blend_have);
  io(s.blend_bias);
  io(s.blend_t_ns);
  io(s.have_classical);
  io(s.last_classical_t_ns);
  io(s.last_classical_seq);
  io(s.last_classical_accel);
  io(s.have_trigger);
  io(s.last_trigger_t_ns);
  io(s.pending_shots);
  io(s.nav_started);
  io(s.nav_t_ns);
  io(s.nav_a);
  io(s.nav_v);
  io(s.nav_p);
}

struct Writer {
  Out& o;
  void operator()(std::uint8_t v) { o.u8(v); }
  void operator()(std::uint32_t v) { o.u32(v); }
  void operator()(std::int32_t v) { o.i32(v); }
  void operator()(std::uint64_t v) { o.u64(v); }
  void operator()(std::int64_t v) { o.i64(v); }
  void operator()(double v) { o.f64(v); }
};

struct Reader {
  In& i;
  void operator()(std::uint8_t& v) { v = i.u8(); }
  void operator()(std::uint32_t& v) { v = i.u32(); }
  void operator()(std::int32_t& v) { v = i.i32(); }
  void operator()(std::uint64_t& v) { v = i.u64(); }
  void operator()(std::int64_t& v) { v = i.i64(); }
  void operator()(double& v) { v = i.f64(); }
};

}  // namespace

const char* to_string(CheckpointStatus s) {
  switch (s) {
    case CheckpointStatus::Ok: return "ok";
    case CheckpointStatus::Truncated: return "truncated (shorter than a checkpoint)";
    case CheckpointStatus::TooLong: return "longer than a checkpoint (trailing bytes)";
    case CheckpointStatus::BadMagic: return "wrong magic (not a qfusion checkpoint)";
    case CheckpointStatus::BadVersion: return "unsupported format version";
    case CheckpointStatus::BadSize: return "payload size does not match the format version";
    case CheckpointStatus::BadCrc: return "CRC-32 mismatch (damaged)";
    case CheckpointStatus::BadValue: return "impossible value (non-finite, negative variance or bad flag)";
  }
  return "?";
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= data[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

std::uint64_t identity_hash(const CheckpointIdentity& id) {
  std::uint8_t buf[4 + 16];
  Out o(buf);
  o.u8(id.mode);
  o.u8(id.estimate_scale_factor);
  o.u8(id.estimate_fringe);
  o.u8(id.channels);
  o.f64(id.half_interrogation_s);
  o.f64(id.wavelength_m);
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < o.size(); ++i) {
    h ^= buf[i];
    h *= 1099511628211ull;
  }
  return h;
}

CheckpointIdentity identity_of(const EngineConfig& cfg) {
  CheckpointIdentity id;
  id.mode = static_cast<std::uint8_t>(cfg.mode);
  id.estimate_scale_factor = cfg.filter.estimate_scale_factor ? 1 : 0;
  // As the engine decides it (engine.cpp): paper mode never tracks the fringe.
  id.estimate_fringe = cfg.mode == Mode::QFusion && cfg.fringe.estimate ? 1 : 0;
  id.channels = static_cast<std::uint8_t>(cfg.atom.channels);
  id.half_interrogation_s = cfg.atom.half_interrogation_s;
  id.wavelength_m = cfg.atom.wavelength_m;
  return id;
}

bool encode_checkpoint(const EngineSnapshot& s, std::uint8_t* out, std::size_t cap) {
  if (out == nullptr || cap < kCheckpointSize) return false;
  Out o(out);
  for (std::uint8_t b : kMagic) o.u8(b);
  o.u32(kCheckpointVersion);
  o.u32(static_cast<std::uint32_t>(kCheckpointPayload));
  Writer w{o};
  fields(w, s);
  o.u32(crc32(out, o.size()));
  return o.size() == kCheckpointSize;
}

CheckpointStatus decode_checkpoint(const std::uint8_t* in, std::size_t n, EngineSnapshot& out) {
  // The magic is checked on what is there first, so a short foreign file
  // is named as foreign rather than as a truncated checkpoint.
  const std::size_t m = n < sizeof kMagic ? n : sizeof kMagic;
  if (in == nullptr && n > 0) return CheckpointStatus::Truncated;
  if (m > 0 && std::memcmp(in, kMagic, m) != 0) return CheckpointStatus::BadMagic;
  if (n < kCheckpointHeader) return CheckpointStatus::Truncated;
  In h(in + sizeof kMagic);
  const std::uint32_t version = h.u32();
  const std::uint32_t payload = h.u32();
  if (version != kCheckpointVersion) return CheckpointStatus::BadVersion;
  if (payload != kCheckpointPayload) return CheckpointStatus::BadSize;
  if (n < kCheckpointSize) return CheckpointStatus::Truncated;
  if (n > kCheckpointSize) return CheckpointStatus::TooLong;
  In c(in + kCheckpointSize - 4);
  if (c.u32() != crc32(in, kCheckpointSize - 4)) return CheckpointStatus::BadCrc;
  EngineSnapshot s;
  In body(in + kCheckpointHeader);
  Reader r{body};
  fields(r, s);
  if (!checkpoint_values_ok(s)) return CheckpointStatus::BadValue;
  out = s;
  return CheckpointStatus::Ok;
}

CheckpointCompat check_compatible(const EngineSnapshot& s, const EngineConfig& cfg) {
  const CheckpointIdentity want = identity_of(cfg);
  const CheckpointIdentity& have = s.identity;
  CheckpointCompat c;
  auto differ = [&c](const char* field, double ckpt, double conf) {
    c.ok = false;
    c.field = field;
    c.checkpoint_value = ckpt;
    c.config_value = conf;
  };
  // Exact comparison on purpose: a different T or lambda is a different fringe.
  if (have.mode != want.mode) {
    differ("engine.mode", have.mode, want.mode);
  } else if (have.estimate_scale_factor != want.estimate_scale_factor) {
    differ("engine.filter.estimate_scale_factor", have.estimate_scale_factor, want.estimate_scale_factor);
  } else if (have.estimate_fringe != want.estimate_fringe) {
    differ("engine.fringe.estimate", have.estimate_fringe, want.estimate_fringe);
  } else if (have.channels != want.channels) {
    differ("engine.atom.channels", have.channels, want.channels);
  } else if (!(have.half_interrogation_s == want.half_interrogation_s)) {
    differ("engine.atom.half_interrogation_s", have.half_interrogation_s, want.half_interrogation_s);
  } else if (!(have.wavelength_m == want.wavelength_m)) {
    differ("engine.atom.wavelength_m", have.wavelength_m, want.wavelength_m);
  }
  return c;
}

}  // namespace qfusion::core
