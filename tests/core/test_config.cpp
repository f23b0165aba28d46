// Config validation: defaults and the paper's configuration pass; every bad
// field is refused with its dotted name ("section.member", config.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "qfusion/core/config.hpp"

using namespace qfusion::core;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Bad {
  std::string field;
  std::function<void(EngineConfig&)> mutate;
  double value;  // NaN for NaN cases
};

void expect_refused(const Bad& b) {
  EngineConfig cfg;
  b.mutate(cfg);
  const ConfigError e = validate(cfg);
  INFO("expected refusal of " << b.field << " = " << b.value << "; got ok = " << e.ok << ", field \""
                              << e.field << "\", rule \"" << e.rule << "\"");
  REQUIRE_FALSE(e.ok);
  CHECK(std::string(e.field).rfind(b.field, 0) == 0);  // exact, or "atom.phi0_rad[0]" style
  CHECK(std::string(e.field).size() <= b.field.size() + 3);
  CHECK(std::string(e.rule).size() > 0);
  if (std::isnan(b.value)) {
    CHECK(std::isnan(e.value));
  } else {
    CHECK(e.value == b.value);
  }
}
}  // namespace

TEST_CASE("default and paper configurations validate", "[config]") {
  const ConfigError d = validate(EngineConfig{});
  INFO("default: field " << d.field << " rule " << d.rule);
  CHECK(d.ok);
  const EngineConfig p = paper_config();
  const ConfigError pe = validate(p);
  INFO("paper: field " << pe.field << " rule " << pe.rule);
  CHECK(pe.ok);
  CHECK(p.mode == Mode::Paper);
  CHECK(p.atom.channels == 1);
  CHECK(p.quantum.model == QuantumNoise::Acceleration);
  // the paper's values (sections 3-4)
  CHECK(p.atom.wavelength_m == 780e-9);
  CHECK(p.atom.half_interrogation_s == 1e-3);
  CHECK(p.atom.atoms_nominal == 1e4);
  CHECK(p.classical.rate_hz == 200.0);
  CHECK(p.classical.white_sigma == 1.4e-3);
  CHECK(p.filter.gm_tau_s == 2000.0);
  CHECK(p.filter.gm_sigma == 1e-3);
}

TEST_CASE("valid edge values are accepted", "[config]") {
  auto ok = [](const std::function<void(EngineConfig&)>& m) {
    EngineConfig c;
    m(c);
    return validate(c).ok;
  };
  CHECK(ok([](EngineConfig& c) { c.atom.channels = 2; }));
  CHECK(ok([](EngineConfig& c) { c.atom.contrast = 1.0; }));
  CHECK(ok([](EngineConfig& c) { c.atom.contrast = 0.3; }));
  CHECK(ok([](EngineConfig& c) { c.filter.innovation_gate_sigma = 0.0; }));  // 0 disables
  CHECK(ok([](EngineConfig& c) { c.filter.output_bias_tau_s = 0.0; }));      // 0: the output steps with b
  CHECK(ok([](EngineConfig& c) { c.filter.output_bias_tau_s = 1e6; }));
  CHECK(ok([](EngineConfig& c) { c.filter.estimate_scale_factor = true; }));
  CHECK(ok([](EngineConfig& c) { c.resolver.max_p_wrong = 0.1; }));
  CHECK(ok([](EngineConfig& c) { c.quantum.sigma_choice = SigmaChoice::Paper; }));
  CHECK(ok([](EngineConfig& c) { c.dual = DualCombine::Switch; }));
  CHECK(ok([](EngineConfig& c) { c.mode = Mode::Paper; }));
}

TEST_CASE("each invalid field is refused with its dotted name", "[config]") {
  const std::vector<Bad> bad = {
      {"atom.wavelength_m", [](EngineConfig& c) { c.atom.wavelength_m = -780e-9; }, -780e-9},
      {"atom.wavelength_m", [](EngineConfig& c) { c.atom.wavelength_m = 0.0; }, 0.0},
      {"atom.half_interrogation_s", [](EngineConfig& c) { c.atom.half_interrogation_s = 0.0; }, 0.0},
      {"atom.half_interrogation_s", [](EngineConfig& c) { c.atom.half_interrogation_s = -1e-3; }, -1e-3},
      {"atom.channels", [](EngineConfig& c) { c.atom.channels = 3; }, 3.0},
      {"atom.channels", [](EngineConfig& c) { c.atom.channels = 0; }, 0.0},
      {"atom.channels", [](EngineConfig& c) { c.atom.channels = -1; }, -1.0},
      {"atom.contrast", [](EngineConfig& c) { c.atom.contrast = 0.0; }, 0.0},
      {"atom.contrast", [](EngineConfig& c) { c.atom.contrast = 1.2; }, 1.2},
      {"atom.contrast", [](EngineConfig& c) { c.atom.contrast = -0.5; }, -0.5},
      {"atom.atoms_nominal", [](EngineConfig& c) { c.atom.atoms_nominal = 0.0; }, 0.0},
      {"classical.rate_hz", [](EngineConfig& c) { c.classical.rate_hz = 0.0; }, 0.0},
      {"classical.rate_hz", [](EngineConfig& c) { c.classical.rate_hz = -200.0; }, -200.0},
      {"classical.white_sigma", [](EngineConfig& c) { c.classical.white_sigma = -1e-3; }, -1e-3},
      {"classical.range", [](EngineConfig& c) { c.classical.range = 0.0; }, 0.0},
      {"classical.max_gap_s", [](EngineConfig& c) { c.classical.max_gap_s = 0.0; }, 0.0},
      {"classical.prediction_sigma", [](EngineConfig& c) { c.classical.prediction_sigma = -1.0; }, -1.0},
      {"filter.gm_tau_s", [](EngineConfig& c) { c.filter.gm_tau_s = 0.0; }, 0.0},
      {"filter.gm_tau_s", [](EngineConfig& c) { c.filter.gm_tau_s = -5.0; }, -5.0},
      {"filter.gm_sigma", [](EngineConfig& c) { c.filter.gm_sigma = -1e-3; }, -1e-3},
      {"filter.const_bias_sigma0", [](EngineConfig& c) { c.filter.const_bias_sigma0 = -1.0; }, -1.0},
      {"filter.scale_factor_sigma0", [](EngineConfig& c) { c.filter.scale_factor_sigma0 = -1.0; }, -1.0},
      {"filter.innovation_gate_sigma", [](EngineConfig& c) { c.filter.innovation_gate_sigma = -1.0; }, -1.0},
      {"filter.output_bias_tau_s", [](EngineConfig& c) { c.filter.output_bias_tau_s = -1.0; }, -1.0},
      {"filter.output_bias_tau_s", [](EngineConfig& c) { c.filter.output_bias_tau_s = 2e6; }, 2e6},
      {"resolver.max_p_wrong", [](EngineConfig& c) { c.resolver.max_p_wrong = 0.0; }, 0.0},
      {"resolver.max_p_wrong", [](EngineConfig& c) { c.resolver.max_p_wrong = 0.5; }, 0.5},
      {"resolver.max_p_wrong", [](EngineConfig& c) { c.resolver.max_p_wrong = 0.7; }, 0.7},
      {"resolver.max_p_wrong", [](EngineConfig& c) { c.resolver.max_p_wrong = -1e-6; }, -1e-6},
      {"resolver.residual_sigma", [](EngineConfig& c) { c.resolver.residual_sigma = 0.0; }, 0.0},
      {"resolver.min_slope", [](EngineConfig& c) { c.resolver.min_slope = -0.1; }, -0.1},
      {"resolver.min_slope", [](EngineConfig& c) { c.resolver.min_slope = 1.5; }, 1.5},
      {"resolver.paper_search_halfwidth", [](EngineConfig& c) { c.resolver.paper_search_halfwidth = -1; }, -1.0},
      {"quantum.paper_sigma", [](EngineConfig& c) { c.quantum.paper_sigma = 0.0; }, 0.0},
      {"quantum.detection_sigma", [](EngineConfig& c) { c.quantum.detection_sigma = -0.01; }, -0.01},
      {"timing.readout_timeout_s", [](EngineConfig& c) { c.timing.readout_timeout_s = 0.0; }, 0.0},
      {"timing.min_trigger_period_s", [](EngineConfig& c) { c.timing.min_trigger_period_s = -0.1; }, -0.1},
      {"timing.max_readout_latency_s", [](EngineConfig& c) { c.timing.max_readout_latency_s = 0.0; }, 0.0},
      {"timing.aiding_timeout_s", [](EngineConfig& c) { c.timing.aiding_timeout_s = 0.0; }, 0.0},
  };
  for (const Bad& b : bad) expect_refused(b);
}

TEST_CASE("NaN in any floating-point field is refused with its name", "[config]") {
  const std::vector<Bad> bad = {
      {"atom.wavelength_m", [](EngineConfig& c) { c.atom.wavelength_m = kNaN; }, kNaN},
      {"atom.half_interrogation_s", [](EngineConfig& c) { c.atom.half_interrogation_s = kNaN; }, kNaN},
      {"atom.phi0_rad", [](EngineConfig& c) { c.atom.phi0_rad[0] = kNaN; }, kNaN},
      {"atom.contrast", [](EngineConfig& c) { c.atom.contrast = kNaN; }, kNaN},
      {"atom.offset", [](EngineConfig& c) { c.atom.offset = kNaN; }, kNaN},
      {"atom.atoms_nominal", [](EngineConfig& c) { c.atom.atoms_nominal = kNaN; }, kNaN},
      {"quantum.paper_sigma", [](EngineConfig& c) { c.quantum.paper_sigma = kNaN; }, kNaN},
      {"quantum.detection_sigma", [](EngineConfig& c) { c.quantum.detection_sigma = kNaN; }, kNaN},
      {"classical.rate_hz", [](EngineConfig& c) { c.classical.rate_hz = kNaN; }, kNaN},
      {"classical.white_sigma", [](EngineConfig& c) { c.classical.white_sigma = kNaN; }, kNaN},
      {"classical.range", [](EngineConfig& c) { c.classical.range = kNaN; }, kNaN},
      {"classical.max_gap_s", [](EngineConfig& c) { c.classical.max_gap_s = kNaN; }, kNaN},
      {"classical.prediction_sigma", [](EngineConfig& c) { c.classical.prediction_sigma = kNaN; }, kNaN},
      {"filter.const_bias_sigma0", [](EngineConfig& c) { c.filter.const_bias_sigma0 = kNaN; }, kNaN},
      {"filter.gm_sigma", [](EngineConfig& c) { c.filter.gm_sigma = kNaN; }, kNaN},
      {"filter.gm_tau_s", [](EngineConfig& c) { c.filter.gm_tau_s = kNaN; }, kNaN},
      {"filter.scale_factor_sigma0", [](EngineConfig& c) { c.filter.scale_factor_sigma0 = kNaN; }, kNaN},
      {"filter.innovation_gate_sigma", [](EngineConfig& c) { c.filter.innovation_gate_sigma = kNaN; }, kNaN},
      {"filter.converged_sigma", [](EngineConfig& c) { c.filter.converged_sigma = kNaN; }, kNaN},
      {"filter.output_bias_tau_s", [](EngineConfig& c) { c.filter.output_bias_tau_s = kNaN; }, kNaN},
      {"resolver.max_p_wrong", [](EngineConfig& c) { c.resolver.max_p_wrong = kNaN; }, kNaN},
      {"resolver.residual_sigma", [](EngineConfig& c) { c.resolver.residual_sigma = kNaN; }, kNaN},
      {"resolver.min_slope", [](EngineConfig& c) { c.resolver.min_slope = kNaN; }, kNaN},
      {"timing.readout_timeout_s", [](EngineConfig& c) { c.timing.readout_timeout_s = kNaN; }, kNaN},
      {"timing.min_trigger_period_s", [](EngineConfig& c) { c.timing.min_trigger_period_s = kNaN; }, kNaN},
      {"timing.max_readout_latency_s", [](EngineConfig& c) { c.timing.max_readout_latency_s = kNaN; }, kNaN},
      {"timing.aiding_timeout_s", [](EngineConfig& c) { c.timing.aiding_timeout_s = kNaN; }, kNaN},
  };
  for (const Bad& b : bad) expect_refused(b);
}

TEST_CASE("out-of-range enum values are refused", "[config]") {
  EngineConfig c;
  c.mode = static_cast<Mode>(7);
  const ConfigError e = validate(c);
  CHECK_FALSE(e.ok);
  CHECK(std::string(e.field) == "mode");
  EngineConfig q;
  q.quantum.model = static_cast<QuantumNoise>(9);
  const ConfigError eq = validate(q);
  CHECK_FALSE(eq.ok);
  CHECK(std::string(eq.field) == "quantum.model");
}
