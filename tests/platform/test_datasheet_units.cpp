// Datasheet units: the conversions against hand-derived values, the keys in
// the configuration and their refusals (docs/scenarios.md).
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "config_test_helpers.hpp"
#include "qfusion/config/datasheet_units.hpp"
#include "qfusion/config/sim_scenario.hpp"

using namespace qfusion;
using namespace qfusion::config;
using config::config_test::errors_of;
using config::config_test::parse;

namespace {

// Relative agreement to 1e-12 (the conversions are a few multiplications).
bool near(double got, double want) { return std::abs(got - want) <= 1e-12 * std::abs(want); }

bool has_error(const std::vector<std::string>& errors, const std::string& text) {
  for (const auto& e : errors) {
    if (e == text) return true;
  }
  return false;
}

}  // namespace

TEST_CASE("datasheet units: noise density, VRW, bias instability, ppm and atom sensitivity by hand", "[config][units]") {
  // 1 ug = 1e-6 * 9.80665 m/s^2.
  CHECK(near(units::ug_to_m_s2(25.0), 2.4516625e-4));
  // 25 ug/sqrt(Hz) one-sided at 1 kHz, bandwidth = Nyquist = 500 Hz:
  //   sigma^2 = D^2 * 500 -> sigma = 25e-6 * 9.80665 * sqrt(500) = 5.48208e-3 m/s^2 per sample.
  CHECK(near(units::white_sigma_from_density(units::ug_to_m_s2(25.0), 1000.0), 25e-6 * 9.80665 * std::sqrt(500.0)));
  CHECK(std::abs(units::white_sigma_from_density(units::ug_to_m_s2(25.0), 1000.0) - 5.48208e-3) < 1e-8);
  // The paper's 1.4e-3 m/s^2 per sample at 200 Hz is D = 1.4e-3 / sqrt(100) = 1.4e-4 m/s^2/sqrt(Hz).
  CHECK(near(units::white_sigma_from_density(1.4e-4, 200.0), 1.4e-3));
  CHECK(near(units::density_from_white_sigma(1.4e-3, 200.0), 1.4e-4));
  // VRW 0.06 m/s/sqrt(h) = 0.06 / 60 = 1e-3 m/s/sqrt(s); at 200 Hz the per-sample
  // sigma integrates to 1e-3 sqrt(t) when sigma = 1e-3 * sqrt(200) = 1.41421e-2.
  CHECK(near(units::white_sigma_from_vrw(0.06, 200.0), 1e-3 * std::sqrt(200.0)));
  CHECK(near(units::vrw_from_white_sigma(1e-3 * std::sqrt(200.0), 200.0), 0.06));
  // One-sided density D and IEEE 952's N: N = D / sqrt(2) (m/s/sqrt(s)), x60 per sqrt(h).
  CHECK(near(units::vrw_from_white_sigma(units::white_sigma_from_density(1e-4, 400.0), 400.0),
             1e-4 / std::sqrt(2.0) * 60.0));
  // Bias instability 10 ug (Allan floor): sigma_GM = 10e-6 * 9.80665 / 0.6173642831.
  CHECK(near(units::gm_sigma_from_bias_instability(units::ug_to_m_s2(10.0)), 10e-6 * 9.80665 / 0.6173642831));
  // ... and the peak of that Gauss-Markov's Allan deviation is the floor again:
  // scanning tau over 0.1 .. 10 tau_c in steps of 1e-3 tau_c finds the maximum
  // of sqrt((2x - 3 + 4e^-x - e^-2x) / x^2) at x = 1.893 (flat there: the step
  // error is below 1e-6 relative).
  double peak = 0.0, at = 0.0;
  for (int i = 100; i <= 10000; ++i) {
    const double tau = 100.0 * i * 1e-3;  // tau_c = 100 s
    const double d = units::gm_allan_deviation(1.0, 100.0, tau);
    if (d > peak) {
      peak = d;
      at = tau;
    }
  }
  CHECK(std::abs(peak - units::kGmAllanPeak) < 1e-6);
  CHECK(std::abs(at - 189.3) < 0.5);
  // Well below tau_c a Gauss-Markov is a random walk of intensity q = 2 sigma^2 / tau_c
  // (IEEE 952 rate random walk: sigma_A^2 = q tau / 3): expanding the exponentials to
  // x^3 gives 2x - 3 + 4e^-x - e^-2x = 2x^3/3, so sigma_A -> sigma sqrt(2 tau / (3 tau_c)).
  // (At x = 1e-3 the cancellation costs ~1e-7 relative; the next term -3x/8 relative: 3.8e-4.)
  CHECK(std::abs(units::gm_allan_deviation(1.0, 100.0, 0.1) / std::sqrt(0.2 / 300.0) - 1.0) < 5e-4);
  // 100 ppm = 1e-4.
  CHECK(near(units::ppm_to_fraction(100.0), 1e-4));
  // Atom sensitivity 1e-7 m/s^2/sqrt(Hz) at one shot per 0.25 s: sigma(tau) = K / sqrt(tau)
  // and 4 shots per second, so sigma_shot = 1e-7 * sqrt(4) = 2e-7 m/s^2.
  CHECK(near(units::shot_sigma_from_sensitivity(1e-7, 0.25), 2e-7));
}

TEST_CASE("datasheet keys: converted at load into the engine and the true sensor", "[config][units]") {
  DaemonConfig c;
  const ConfigResult r = parse(R"(
[engine.classical]
rate_hz = 1000
noise_density_ug_per_rthz = 25
[engine.filter]
bias_instability_ug = 10
bias_instability_tau_s = 300
[engine.quantum]
sensitivity_ug_per_rthz = 0.5
[sim]
shot_period_s = 0.25
velocity_random_walk_m_s_per_rth = 0.06
gm_sigma_ug = 50
gm_tau_s = 1000
const_bias_ug = -200
scale_factor_ppm = 150
truth = "vibration"
)", c);
  INFO(r.message());
  REQUIRE(r.ok);
  CHECK(near(c.engine.classical.white_sigma, 25e-6 * 9.80665 * std::sqrt(500.0)));
  CHECK(near(c.engine.filter.gm_sigma, 10e-6 * 9.80665 / 0.6173642831));
  CHECK(c.engine.filter.gm_tau_s == 300.0);
  // 0.5 ug/sqrt(Hz) at 4 shots/s: 0.5e-6 * 9.80665 * 2 m/s^2 per shot, the accel model's paper sigma.
  CHECK(near(c.engine.quantum.paper_sigma, 0.5e-6 * 9.80665 * 2.0));
  CHECK(c.engine.quantum.sigma_choice == core::SigmaChoice::Paper);
  CHECK(near(c.sim.white_sigma, 1e-3 * std::sqrt(1000.0)));
  CHECK(near(c.sim.gm_sigma, 50e-6 * 9.80665));
  CHECK(c.sim.gm_tau_s == 1000.0);
  CHECK(near(c.sim.const_bias, -200e-6 * 9.80665));
  CHECK(near(c.sim.scale_factor, 150e-6));
  CHECK(c.sim.truth == SimSettings::Truth::Vibration);
  REQUIRE(c.datasheet.size() == 8);
  CHECK(c.datasheet[0].model_key == "engine.quantum.paper_sigma");
  CHECK(c.datasheet[0].key == "engine.quantum.sensitivity_ug_per_rthz");
  CHECK(c.datasheet[1].key == "engine.classical.noise_density_ug_per_rthz");
  CHECK(c.datasheet[1].value == 25.0);
  CHECK(c.datasheet[1].unit == "ug/sqrt(Hz)");

  // qfusiond's tools run the gm and static truths only: a vibration truth is refused.
  sim::ScenarioConfig s;
  std::string err;
  CHECK_FALSE(scenario_config(c, s, err));
  CHECK(err ==
        "sim.truth = \"vibration\": this tool runs the \"gm\" or \"static\" truth (sled and vibration: "
        "qfusion-sim run / montecarlo --config)");
  // The true sensor takes [sim]'s values, the filter keeps [engine]'s.
  c.sim.truth = SimSettings::Truth::GaussMarkov;
  REQUIRE(scenario_config(c, s, err));
  CHECK(s.classical.white_sigma == c.sim.white_sigma);
  CHECK(s.classical.gm_sigma == c.sim.gm_sigma);
  CHECK(s.classical.gm_tau_s == 1000.0);
  CHECK(s.classical.const_bias == c.sim.const_bias);
}

TEST_CASE("datasheet keys: a config without them reads as before", "[config][units]") {
  DaemonConfig c;
  REQUIRE(parse("[engine.classical]\nwhite_sigma = 2e-3\n[sim]\ntruth_sigma_a = 0.5\n", c).ok);
  CHECK(c.datasheet.empty());
  CHECK(c.sim.truth == SimSettings::Truth::GaussMarkov);
  sim::ScenarioConfig s;
  std::string err;
  REQUIRE(scenario_config(c, s, err));
  CHECK(s.classical.white_sigma == 2e-3);
  CHECK(s.classical.gm_sigma == c.engine.filter.gm_sigma);
  CHECK(s.classical.gm_tau_s == c.engine.filter.gm_tau_s);
  CHECK(s.truth.sigma_a == 0.5);
  // static: no motion.
  REQUIRE(parse("[sim]\ntruth = \"static\"\n", c).ok);
  REQUIRE(scenario_config(c, s, err));
  CHECK(s.truth.sigma_a == 0.0);
}

TEST_CASE("datasheet keys: duplicate, negative, unknown, unit-less and unpaired keys are refused", "[config][units]") {
  // Two keys for one parameter.
  CHECK(has_error(errors_of("[engine.classical]\nwhite_sigma = 1e-3\nnoise_density_ug_per_rthz = 25\n"),
                  "engine.classical.white_sigma: conflicts: engine.classical.white_sigma and "
                  "engine.classical.noise_density_ug_per_rthz all set the white noise: give one of them"));
  CHECK(has_error(errors_of("[sim]\nnoise_density_m_s2_per_rthz = 1e-4\nvelocity_random_walk_m_s_per_rth = 0.01\n"),
                  "sim.noise_density_m_s2_per_rthz: conflicts: sim.noise_density_m_s2_per_rthz and "
                  "sim.velocity_random_walk_m_s_per_rth all set the white noise: give one of them"));
  CHECK(has_error(errors_of("[sim]\nscale_factor = 1e-4\nscale_factor_ppm = 100\n"),
                  "sim.scale_factor: conflicts: sim.scale_factor and sim.scale_factor_ppm all set the "
                  "scale-factor error: give one of them"));
  // A negative density.
  CHECK(has_error(errors_of("[engine.classical]\nnoise_density_ug_per_rthz = -25\n"),
                  "engine.classical.noise_density_ug_per_rthz = -25: must be > 0 ug/sqrt(Hz) (line 2)"));
  // A misspelt key.
  const auto unknown = errors_of("[engine.classical]\nnoise_densty_ug_per_rthz = 25\n");
  REQUIRE(unknown.size() == 1);
  CHECK(unknown[0].rfind("unknown key 'engine.classical.noise_densty_ug_per_rthz' (line 2)", 0) == 0);
  // No unit in the name.
  CHECK(has_error(errors_of("[engine.classical]\nnoise_density = 25\n"),
                  "engine.classical.noise_density: has no unit in its name: write it as "
                  "noise_density_ug_per_rthz or noise_density_m_s2_per_rthz"));
  CHECK(has_error(errors_of("[sim]\nbias_instability = 10\n"),
                  "sim.bias_instability: has no unit in its name: write it as bias_instability_ug (with "
                  "bias_instability_tau_s)"));
  // The floor without its correlation time.
  CHECK(has_error(errors_of("[engine.filter]\nbias_instability_ug = 10\n"),
                  "engine.filter.bias_instability_ug: bias_instability_ug and bias_instability_tau_s go together "
                  "(the Allan floor and its correlation time)"));
  // The atom sensitivity is the accel model's sigma_q.
  CHECK(has_error(errors_of("[engine.quantum]\nmodel = \"projection\"\nsensitivity_m_s2_per_shot = 1e-4\n"),
                  "engine.quantum.model: the atom sensitivity keys are the \"accel\" model's sigma_q: set model = "
                  "\"accel\""));
  CHECK(has_error(errors_of("[engine.quantum]\nsigma_choice = \"formula\"\nsensitivity_m_s2_per_shot = 1e-4\n"),
                  "engine.quantum.sigma_choice: the atom sensitivity keys set sigma_q: sigma_choice must be "
                  "\"paper\" or not given"));
  // static truth has no sigma_a.
  CHECK(has_error(errors_of("[sim]\ntruth = \"static\"\ntruth_sigma_a = 1\n"),
                  "sim.truth_sigma_a: conflicts with truth = \"static\" (no motion: sigma_a = 0)"));
  CHECK(has_error(errors_of("[sim]\ntruth = \"gauss\"\n"),
                  "sim.truth = \"gauss\": must be \"gm\" (band-limited Gauss-Markov), \"sled\", \"vibration\" or "
                  "\"static\" (a = 0) (line 2)"));
}
