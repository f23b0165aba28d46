// Fault names, defaults and the spec-string parser (faults.hpp).
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

#include "qfusion/core/dmath.hpp"
#include "qfusion/sim/faults.hpp"

namespace qfusion::sim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// name, size unit, default dur, default rate, default size, transient
constexpr FaultKindInfo kInfo[] = {
    {"classical.loss", "", 60.0, 0.05, 0.0, true},
    {"classical.burst_loss", "", 2.0, 0.0, 0.0, true},
    {"classical.duplicate", "", 60.0, 0.05, 0.0, true},
    {"classical.reorder", "", 60.0, 0.05, 0.0, true},
    {"classical.stuck", "", 5.0, 0.0, 0.0, true},
    {"classical.spike", "m/s^2", 60.0, 0.01, 5.0, true},
    {"classical.saturation", "m/s^2 (clip level)", 10.0, 0.0, 0.5, true},
    {"classical.bias_step", "m/s^2", kInf, 0.0, 0.02, false},
    {"classical.scale_step", "- (scale-factor change)", kInf, 0.0, 1e-3, false},
    {"trigger.missing", "", 60.0, 0.2, 0.0, true},
    {"trigger.spurious", "", 60.0, 0.5, 0.0, true},
    {"trigger.jitter", "s", 60.0, 0.0, 1e-3, true},
    {"readout.missing", "", 60.0, 0.2, 0.0, true},
    {"readout.late", "s (extra delay)", 60.0, 0.2, 1.0, true},
    {"readout.range", "- (|S| sent)", 60.0, 0.2, 3.0, true},
    {"readout.nan", "", 60.0, 0.2, 0.0, true},
    {"atom.collapse", "- (N factor)", 30.0, 0.0, 0.01, true},
    {"atom.contrast_loss", "- (C factor)", 30.0, 0.0, 0.6, true},
    // The drifts ramp over dur and then stay (no end). The injector does not
    // know the run's length, so the default ramp is 1000 s: the length of
    // the Monte Carlo studies' runs.
    {"atom.contrast_drift", "- (C factor at the ramp's end)", 1000.0, 0.0, 0.6, false},
    {"atom.offset_drift", "- (offset added at the ramp's end)", 1000.0, 0.0, 0.1, false},
    {"time.backwards", "s (jump back)", 2.0, 0.0, 1.0, true},
    {"bus.off", "", 5.0, 0.0, 0.0, true},
};
static_assert(sizeof kInfo / sizeof kInfo[0] == static_cast<std::size_t>(FaultKind::kCount));

bool parse_number(const std::string& v, double& out) {
  if (v == "inf") {
    out = kInf;
    return true;
  }
  if (v.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(v.c_str(), &end);
  return errno == 0 && end == v.c_str() + v.size() && core::dm::is_finite(out);
}

std::string trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t')) --e;
  return std::string(s.substr(b, e - b));
}

// Range checks per kind; returns "" or the complaint.
std::string check(const FaultSpec& f) {
  const FaultKindInfo& k = kind_info(f.kind);
  if (!(f.t_s >= 0.0)) return "t must be >= 0";
  if (!(f.dur_s > 0.0)) return "dur must be > 0";
  const bool prob = f.kind != FaultKind::TriggerSpurious && k.rate > 0.0;
  if (prob && !(f.rate > 0.0 && f.rate <= 1.0)) return "rate must be a probability in (0, 1]";
  if (f.kind == FaultKind::TriggerSpurious && !(f.rate > 0.0 && f.rate <= 100.0)) {
    return "rate must be in (0, 100] edges per second";
  }
  if (f.kind == FaultKind::TriggerSpurious && !(f.dur_s < kInf)) return "dur must be finite";
  switch (f.kind) {
    case FaultKind::ClassicalSpike:
    case FaultKind::ClassicalBiasStep:
      if (!(f.size >= -1e6 && f.size <= 1e6) || f.size == 0.0) return "size must be non-zero, |size| <= 1e6 m/s^2";
      break;
    case FaultKind::ClassicalSaturation:
      if (!(f.size > 0.0)) return "size (clip level) must be > 0";
      break;
    case FaultKind::ClassicalScaleStep:
      if (!(f.size > -0.5 && f.size < 0.5) || f.size == 0.0) return "size must be non-zero, in (-0.5, 0.5)";
      break;
    case FaultKind::TriggerJitter:
      if (!(f.size > 0.0 && f.size < 0.1)) return "size must be in (0, 0.1) s";
      break;
    case FaultKind::ReadoutLate:
      if (!(f.size > 0.0 && f.size <= 100.0)) return "size must be in (0, 100] s";
      break;
    case FaultKind::ReadoutRange:
      if (!(f.size > 1.0 && f.size <= 1e6)) return "size must be in (1, 1e6] (outside the fringe)";
      break;
    case FaultKind::AtomCollapse:
      if (!(f.size > 0.0 && f.size < 1.0)) return "size (atom-number factor) must be in (0, 1)";
      break;
    case FaultKind::ContrastLoss:
      if (!(f.size > 0.0 && f.size < 1.0)) return "size (contrast factor) must be in (0, 1)";
      break;
    case FaultKind::ContrastDrift:
      if (!(f.size > 0.0 && f.size < 1.0)) return "size (contrast factor) must be in (0, 1)";
      if (!(f.dur_s < kInf)) return "dur (the ramp) must be finite";
      break;
    case FaultKind::OffsetDrift:
      if (!(f.size >= -1.0 && f.size <= 1.0) || f.size == 0.0) return "size must be non-zero, in [-1, 1]";
      if (!(f.dur_s < kInf)) return "dur (the ramp) must be finite";
      break;
    case FaultKind::TimeBackwards:
      if (!(f.size > 0.0 && f.size <= 1e4)) return "size must be in (0, 1e4] s";
      if (!(f.dur_s < kInf)) return "dur must be finite";
      break;
    default: break;
  }
  return "";
}

bool parse_one(std::string_view text, FaultSpec& f, std::string& err) {
  const std::string s = trim(text);
  const std::size_t at = s.find('@');
  const std::string name = s.substr(0, at);
  int kind = -1;
  for (int i = 0; i < static_cast<int>(FaultKind::kCount); ++i) {
    if (name == kInfo[i].name) kind = i;
  }
  if (kind < 0) {
    err = "unknown fault '" + name + "' (known:";
    for (const auto& k : kInfo) err += std::string(" ") + k.name;
    err += ")";
    return false;
  }
  f = default_spec(static_cast<FaultKind>(kind));
  if (at != std::string::npos) {
    std::string rest = s.substr(at + 1);
    if (rest.empty()) {
      err = "'" + s + "': nothing after '@'";
      return false;
    }
    std::size_t pos = 0;
    while (pos <= rest.size()) {
      std::size_t comma = rest.find(',', pos);
      if (comma == std::string::npos) comma = rest.size();
      const std::string kv = trim(std::string_view(rest).substr(pos, comma - pos));
      const std::size_t eq = kv.find('=');
      if (eq == std::string::npos) {
        err = "'" + s + "': expected key=value, got '" + kv + "'";
        return false;
      }
      const std::string key = trim(std::string_view(kv).substr(0, eq));
      const std::string val = trim(std::string_view(kv).substr(eq + 1));
      double v = 0.0;
      if (!parse_number(val, v) || (key != "dur" && !core::dm::is_finite(v))) {
        err = "'" + s + "': " + key + "=" + val + " is not a finite number";
        return false;
      }
      if (key == "t") {
        f.t_s = v;
      } else if (key == "dur") {
        f.dur_s = v;
      } else if (key == "rate") {
        f.rate = v;
      } else if (key == "size") {
        f.size = v;
      } else {
        err = "'" + s + "': unknown key '" + key + "' (t, dur, rate, size)";
        return false;
      }
      pos = comma + 1;
    }
  }
  const std::string bad = check(f);
  if (!bad.empty()) {
    err = "'" + s + "': " + bad;
    return false;
  }
  return true;
}

std::string num(double v) {
  if (v == kInf) return "inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

const FaultKindInfo& kind_info(FaultKind k) { return kInfo[static_cast<int>(k)]; }

FaultSpec default_spec(FaultKind k) {
  const FaultKindInfo& i = kind_info(k);
  FaultSpec f;
  f.kind = k;
  f.dur_s = i.dur_s;
  f.rate = i.rate;
  f.size = i.size;
  return f;
}

FaultParse parse_faults(std::string_view text) {
  FaultParse out;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t semi = text.find(';', pos);
    if (semi == std::string_view::npos) semi = text.size();
    const std::string one = trim(text.substr(pos, semi - pos));
    if (one.empty()) {
      out.error = "empty fault spec";
      return out;
    }
    FaultSpec f;
    if (!parse_one(one, f, out.error)) return out;
    out.faults.push_back(f);
    pos = semi + 1;
  }
  out.ok = true;
  return out;
}

std::string to_spec(const FaultSpec& f) {
  return std::string(kind_info(f.kind).name) + "@t=" + num(f.t_s) + ",dur=" + num(f.dur_s) + ",rate=" + num(f.rate) +
         ",size=" + num(f.size);
}

}  // namespace qfusion::sim
