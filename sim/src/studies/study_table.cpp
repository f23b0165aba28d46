// The table of Monte Carlo studies (study_table.hpp) and the preset builder
// over it.
#include "qfusion/sim/study_table.hpp"

#include "qfusion/core/names.hpp"

#include <cstdio>
#include <stdexcept>
#include <string>

namespace qfusion::sim {

const char* profile_str(ProfileKind p) {
  switch (p) {
    case ProfileKind::GaussMarkov: return "gm";
    case ProfileKind::Vibration: return "vibration";
    case ProfileKind::Sled: return "sled";
  }
  return "unknown";
}

namespace {

const std::string kModes[] = {"paper", "qfusion"};

CaseConfig make_case(const std::string& name, const std::string& label, const ScenarioConfig& sc,
                     const core::EngineConfig& base, ProfileKind profile) {
  CaseConfig c;
  c.name = name;
  c.label = label;
  c.scenario = sc;
  c.engine = engine_config(sc, base);
  c.profile = profile;
  return c;
}

core::EngineConfig base_for(const std::string& mode) {
  return mode == "paper" ? core::paper_config() : core::EngineConfig{};
}

// --- The cases of each study ---------------------------------------------------

void figs6_8_cases(const ScenarioConfig& sc, std::vector<CaseConfig>& cases) {
  for (const auto& m : kModes) {
    cases.push_back(make_case(m, m + ", accel noise (sigma_q formula), 1 sensor", sc, base_for(m), ProfileKind::GaussMarkov));
  }
}

void fig9_cases(const ScenarioConfig& sc, std::vector<CaseConfig>& cases) {
  const core::QuantumNoise noises[] = {core::QuantumNoise::Acceleration, core::QuantumNoise::Projection,
                                       core::QuantumNoise::Detection};
  for (core::QuantumNoise n : noises) {
    for (const auto& m : kModes) {
      for (const char* how : {"single", "switch", "weighted"}) {
        ScenarioConfig s = sc;
        s.atom.noise.model = n;
        core::EngineConfig base = base_for(m);
        const std::string h = how;
        if (h == "single") {
          s.atom.atom.channels = 1;
        } else {
          s.atom.atom.channels = 2;
          base.dual = h == "switch" ? core::DualCombine::Switch : core::DualCombine::Weighted;
        }
        const std::string nm = std::string(core::to_string(n)) + "-" + m + "-" + h;
        cases.push_back(make_case(nm, m + ", " + core::to_string(n) + " noise, " + (h == "single" ? "1 sensor" : "2 sensors, " + h),
                                  s, base, ProfileKind::GaussMarkov));
      }
    }
  }
}

// The classical sensor of the faster cases: a 2nd-order Butterworth low-pass
// at a quarter of the rate (a MEMS or quartz digitiser's usual front end:
// -3 dB at rate / 4, -12 dB at Nyquist; flat to 0.1 % and 0.3 ms of group
// delay over 5-50 Hz at 1 kHz), the same physical sensor otherwise.
ScenarioConfig fast_sensor(const ScenarioConfig& sc, double rate_hz) {
  ScenarioConfig s = sc;
  set_classical_rate(s.classical, rate_hz);
  s.classical.anti_alias = AntiAliasConfig{AntiAliasKind::Butterworth, 2, 0.25};
  return s;
}

// The same truth in every case (seed, tones); the fast cases only change the
// classical sensor.
void vibration_cases(const ScenarioConfig& sc, std::vector<CaseConfig>& cases) {
  for (const auto& m : kModes) cases.push_back(make_case(m, m + ", GM + vibration", sc, base_for(m), ProfileKind::Vibration));
  cases.push_back(make_case("qfusion-1khz", "qfusion, GM + vibration, classical 1 kHz (2nd-order low-pass at 250 Hz)",
                            fast_sensor(sc, 1000.0), base_for("qfusion"), ProfileKind::Vibration));
  cases.push_back(make_case("qfusion-4khz", "qfusion, GM + vibration, classical 4 kHz (2nd-order low-pass at 1 kHz)",
                            fast_sensor(sc, 4000.0), base_for("qfusion"), ProfileKind::Vibration));
}

// qfusion without the filter's scale-factor state (its prior variance carries
// the unmodelled scale factor instead): the evidence for the default.
core::EngineConfig no_scale_state() {
  core::EngineConfig e{};
  e.filter.estimate_scale_factor = false;
  return e;
}

void sled_cases(const ScenarioConfig& sc, std::vector<CaseConfig>& cases) {
  for (const auto& m : kModes) cases.push_back(make_case(m, m + ", sled + GM", sc, base_for(m), ProfileKind::Sled));
  cases.push_back(make_case("qfusion-nosf", "qfusion, sled + GM, no scale-factor state", sc, no_scale_state(), ProfileKind::Sled));
}

void scale_factor_cases(const ScenarioConfig& sc, std::vector<CaseConfig>& cases) {
  ScenarioConfig s = sc;
  s.classical.scale_factor = 100e-6;
  cases.push_back(make_case("paper", "paper, 100 ppm", s, base_for("paper"), ProfileKind::Sled));
  cases.push_back(make_case("qfusion", "qfusion, 100 ppm, scale-factor state (the default)", s, base_for("qfusion"), ProfileKind::Sled));
  cases.push_back(make_case("qfusion-nosf", "qfusion, 100 ppm, no scale-factor state", s, no_scale_state(), ProfileKind::Sled));
}

void jitter_cases(const ScenarioConfig& sc, std::vector<CaseConfig>& cases) {
  ScenarioConfig s = sc;
  s.classical.timestamp_jitter_s = 1e-3;
  for (ProfileKind p : {ProfileKind::GaussMarkov, ProfileKind::Sled}) {
    for (const auto& m : kModes) {
      cases.push_back(make_case(m + "-" + profile_str(p), m + ", +-1 ms jitter, " + profile_str(p), s, base_for(m), p));
    }
  }
}

// The fringe drifts ramp over the whole run (t = 0, dur = the duration).
void fringe_drift_cases(const ScenarioConfig& sc, std::vector<CaseConfig>& cases) {
  struct Drift {
    const char* name;
    const char* label;
    FaultKind kind;
    double size;
    bool paper;
  };
  const Drift drifts[] = {
      {"contrast", "contrast 1 -> 0.6", FaultKind::ContrastDrift, 0.6, true},
      {"offset", "offset 0 -> +0.1", FaultKind::OffsetDrift, 0.1, true},
      {"offset-neg", "offset 0 -> -0.1", FaultKind::OffsetDrift, -0.1, false},
  };
  for (const Drift& d : drifts) {
    FaultSpec f = default_spec(d.kind);
    f.dur_s = sc.duration_s;
    f.size = d.size;
    for (const auto& m : kModes) {
      if (m == "paper" && !d.paper) continue;
      CaseConfig c = make_case(m + "-" + d.name, m + ", " + d.label + " over the run", sc, base_for(m),
                               ProfileKind::GaussMarkov);
      c.faults.push_back(f);
      cases.push_back(c);
    }
  }
}

// --- The table -------------------------------------------------------------------

constexpr StudyDefinition kStudies[] = {
    {"figs6-8", "Figs 6-8: RMS over runs of the specific-force, velocity and position errors, classical vs fused",
     1000, figs6_8_cases},
    {"fig9",
     "Fig 9: two quadrature interferometers (phi0 = 0, pi/2): single sensor, switching rule, weighted fusion", 200,
     fig9_cases},
    {"vibration", "Platform vibration: 3 tones of 5-50 Hz (sum of amplitudes up to 5 m/s^2) on the GM profile", 200,
     vibration_cases},
    {"sled", "Rocket sled: sustained +-50 m/s^2 plateaus, ramps at 100 m/s^3, on the GM profile", 200, sled_cases},
    {"scale-factor",
     "Classical scale-factor error of 100 ppm on the sled profile, with and without the filter's scale-factor state",
     200, scale_factor_cases},
    {"jitter", "Classical timestamp jitter U(-1 ms, +1 ms) on the GM and sled profiles", 200, jitter_cases},
    {"fringe-drift",
     "Fringe drift: contrast 1 -> 0.6 or offset 0 -> +-0.1 over the run (injected readings), on the GM profile", 200,
     fringe_drift_cases},
};

}  // namespace

std::span<const StudyDefinition> study_table() { return kStudies; }

const StudyDefinition* find_study(std::string_view name) {
  for (const StudyDefinition& d : kStudies) {
    if (name == d.name) return &d;
  }
  return nullptr;
}

const std::vector<std::string>& study_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const StudyDefinition& d : kStudies) v.emplace_back(d.name);
    return v;
  }();
  return names;
}

void set_classical_rate(StudyConfig& st, double rate_hz) {
  char rate[32];
  std::snprintf(rate, sizeof rate, "%g Hz", rate_hz);
  if (!(rate_hz >= kMinClassicalRateHz && rate_hz <= kMaxClassicalRateHz)) {
    throw std::invalid_argument(std::string("classical rate must be in [100, 4000] Hz (got ") + rate + ")");
  }
  for (CaseConfig& c : st.cases) {
    set_classical_rate(c.scenario.classical, rate_hz);
    const ScenarioError e = validate(c.scenario);
    if (!e.ok) {
      throw std::invalid_argument("case " + c.name + " at " + rate + ": " + e.field + " must be " + e.rule);
    }
    // engine_config takes every sensor field from the scenario and keeps the
    // method (the case's engine), so applying it again only follows the rate.
    c.engine = engine_config(c.scenario, c.engine);
  }
}

StudyConfig make_study(const std::string& name, std::uint64_t seed, std::uint64_t runs, double duration_s) {
  const StudyDefinition* def = find_study(name);
  if (def == nullptr) {
    std::string known;
    for (const std::string& n : study_names()) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown study '" + name + "' (studies: " + known + ")");
  }
  StudyConfig st;
  st.name = name;
  st.seed = seed;
  st.runs = runs != 0 ? runs : def->default_runs;
  st.duration_s = duration_s > 0.0 ? duration_s : 1000.0;
  st.title = def->title;
  ScenarioConfig sc{};
  sc.seed = seed;
  sc.duration_s = st.duration_s;
  def->add_cases(sc, st.cases);
  return st;
}

}  // namespace qfusion::sim
