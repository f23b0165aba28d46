#include "qfusion/core/checkpoint.hpp"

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
  const auto jitter = [&io](auto& j) {
    io(j.n);
    io(j.mean_s);
    io(j.var_s2);
    io(j.skip_next);
  };
  jitter(s.classical_jitter);
  jitter(s.trigger_jitter);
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

bool flag_ok(std::uint8_t f) { return f <= 1u; }

// Bounds no engine state reaches (docs/fuzzing.md, finding 3): a finite but
// huge bias overflowed the resolver's fringe number, a scale factor near -1
// divides by 1 + s, times beyond the engine's input range (+-2^62 ns)
// overflow its differences, a non-PSD covariance gives NaN sigmas.
constexpr double kMaxBias = kClassicalFullScale;  // the classical frame's range [m/s^2]
constexpr double kMaxScale = 0.5;
constexpr double kMaxNavA = 1e4;        // |a_c - b| / (1 + s) <= 4000 / 0.5 [m/s^2]
constexpr double kMaxNavV = 1e15;       // kMaxNavA over 2^63 ns is 9.2e13 m/s
constexpr double kMaxNavP = 1e30;       // and 4.3e23 m

// The fringe estimate (fringe_tracker.hpp): the tracker clips O to [-1, 1]
// and C to [0.05, 1.5] after each update and a refused shot can predict it a
// rate times a shot gap beyond; the estimate in use is always a clipped one
// (or the configured atom.offset / atom.contrast). A contrast at or below 0
// would divide by zero in the signal inversion (atom_model.cpp).
constexpr double kMaxFringeLevel = 2.0;      // |O|, C of the tracker
constexpr double kMinFringeContrast = 0.01;  // C of the tracker
constexpr double kMaxFringeInUse = 1.5;      // |O| <= 1, 0 < C <= 1.5 in use
constexpr double kMaxFringeRate = 1.0;       // |dO/dt|, |dC/dt| [1/s]: a full fringe per second
// Far beyond any knowledge of an O(1) quantity, and finite after a
// prediction over any outage (a rate variance times an outage^2).
constexpr double kMaxFringeVar = 1e12;
constexpr double kMaxTimeS = static_cast<double>(kMaxAbsTimeNs) * 1e-9;

bool within(double v, double bound) { return v >= -bound && v <= bound; }

template <int N>
bool all_finite(const double (&a)[N]) {
  for (double v : a) {
    if (!dm::is_finite(v)) return false;
  }
  return true;
}

// Symmetric with a non-negative diagonal no larger than max_var (row-major N x N).
template <int N>
bool symmetric(const double* P, double max_var) {
  for (int i = 0; i < N; ++i) {
    if (!(P[i * N + i] >= 0.0 && P[i * N + i] <= max_var)) return false;
    for (int j = 0; j < i; ++j) {
      if (P[i * N + j] != P[j * N + i]) return false;
    }
  }
  return true;
}

// Positive semi-definite up to 1e-9 of the largest variance: P + eps I has
// an LDL^T factorisation with positive pivots (P row-major N x N, symmetric,
// diagonal >= 0). The filter's P is row-major too (filter_state.hpp).
template <int N>
bool psd(const double* P) {
  const auto at = [P](int i, int j) { return P[i * N + j]; };
  double m = 0.0;
  for (int i = 0; i < N; ++i) m = at(i, i) > m ? at(i, i) : m;
  if (m == 0.0) {
    for (int i = 0; i < N; ++i) {
      for (int j = i + 1; j < N; ++j) {
        if (at(i, j) != 0.0) return false;
      }
    }
    return true;
  }
  const double eps = 1e-9 * m;
  double L[N][N] = {};
  double D[N] = {};
  for (int j = 0; j < N; ++j) {
    double d = at(j, j) + eps;
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k] * D[k];
    if (!(d > 0.0)) return false;
    D[j] = d;
    for (int i = j + 1; i < N; ++i) {
      double v = at(i, j);
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k] * D[k];
      L[i][j] = v / d;
    }
  }
  return true;
}

bool all_zero(const FringeSnapshot& f) {
  for (double v : f.x) {
    if (v != 0.0) return false;
  }
  for (double v : f.P) {
    if (v != 0.0) return false;
  }
  return f.started == 0 && f.t_s == 0.0 && f.offset == 0.0 && f.contrast == 0.0 && f.var_offset == 0.0 &&
         f.var_contrast == 0.0 && f.cov == 0.0;
}

// One channel's fringe estimate as a tracking engine leaves it.
bool fringe_ok(const FringeSnapshot& f) {
  if (!all_finite(f.x) || !all_finite(f.P)) return false;
  const double nums[] = {f.t_s, f.offset, f.contrast, f.var_offset, f.var_contrast, f.cov};
  if (!all_finite(nums)) return false;
  if (!symmetric<4>(f.P, kMaxFringeVar) || !psd<4>(f.P)) return false;
  if (!within(f.x[0], kMaxFringeLevel) || !(f.x[1] >= kMinFringeContrast && f.x[1] <= kMaxFringeLevel) ||
      !within(f.x[2], kMaxFringeRate) || !within(f.x[3], kMaxFringeRate)) {
    return false;
  }
  if (!flag_ok(f.started) || f.outlier_run >= FringeTracker::kReinflateAfter || !within(f.t_s, kMaxTimeS)) {
    return false;
  }
  if (!within(f.offset, 1.0) || !(f.contrast > 0.0 && f.contrast <= kMaxFringeInUse)) return false;
  const double in_use[4] = {f.var_offset, f.cov, f.cov, f.var_contrast};
  return symmetric<2>(in_use, kMaxFringeVar) && psd<2>(in_use);
}

// An interval estimator (prior_error.hpp): intervals are int64 ns.
bool jitter_ok(const JitterSnapshot& j) {
  const double max_interval_s = 2.0 * kMaxTimeS;
  return j.n >= 0 && flag_ok(j.skip_next) && dm::is_finite(j.mean_s) && dm::is_finite(j.var_s2) && j.mean_s >= 0.0 &&
         j.mean_s <= max_interval_s && j.var_s2 >= 0.0 && j.var_s2 <= max_interval_s * max_interval_s;
}

// A checkpoint whose CRC matches can still hold values no engine produces
// (a bug, or a crafted file): those are refused, never restored.
bool values_ok(const EngineSnapshot& s) {
  if (!all_finite(s.x) || !all_finite(s.P)) return false;
  if (!symmetric<state::kCount>(s.P, std::numeric_limits<double>::max())) return false;
  const double nums[] = {s.identity.half_interrogation_s, s.identity.wavelength_m, s.last_classical_accel,
                         s.nav_a, s.nav_v, s.nav_p};
  for (double v : nums) {
    if (!dm::is_finite(v)) return false;
  }
  using namespace state;
  if (!within(s.x[kConstBias], kMaxBias) || !within(s.x[kGmBias], kMaxBias) || !within(s.x[kScale], kMaxScale)) {
    return false;
  }
  if (!(s.P[flat(kConstBias, kConstBias)] <= kMaxBias * kMaxBias && s.P[flat(kGmBias, kGmBias)] <= kMaxBias * kMaxBias &&
        s.P[flat(kScale, kScale)] <= kMaxScale * kMaxScale)) {
    return false;
  }
  if (!psd<state::kCount>(s.P)) return false;
  if (!within(s.last_classical_accel, kMaxBias) || !within(s.nav_a, kMaxNavA) || !within(s.nav_v, kMaxNavV) ||
      !within(s.nav_p, kMaxNavP)) {
    return false;
  }
  const std::int64_t times[] = {s.engine_t_ns, s.filter_t_ns, s.last_accepted_t_ns, s.last_classical_t_ns,
                                s.last_trigger_t_ns, s.nav_t_ns};
  for (std::int64_t t : times) {
    if (!time_in_range(t)) return false;
  }
  const std::uint8_t flags[] = {s.identity.estimate_scale_factor, s.identity.estimate_fringe, s.filter_started,
                                s.have_accepted_shot, s.have_classical, s.have_trigger, s.nav_started};
  for (std::uint8_t f : flags) {
    if (!flag_ok(f)) return false;
  }
  if (!(s.identity.mode <= static_cast<std::uint8_t>(Mode::QFusion) && s.identity.channels >= 1 &&
        s.identity.channels <= kMaxChannels && s.config_hash == identity_hash(s.identity))) {
    return false;
  }
  // Only qfusion mode tracks the fringe; a channel it does not track is all zero.
  if (s.identity.estimate_fringe != 0 && s.identity.mode != static_cast<std::uint8_t>(Mode::QFusion)) return false;
  for (int ch = 0; ch < kMaxChannels; ++ch) {
    const bool tracked = s.identity.estimate_fringe != 0 && ch < s.identity.channels;
    if (tracked ? !fringe_ok(s.fringe[ch]) : !all_zero(s.fringe[ch])) return false;
  }
  return jitter_ok(s.classical_jitter) && jitter_ok(s.trigger_jitter);
}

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
  if (!values_ok(s)) return CheckpointStatus::BadValue;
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
