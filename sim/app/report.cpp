#include "report.hpp"

#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/counters.hpp"
#include "qfusion/core/fringe_resolver.hpp"
#include "qfusion/core/names.hpp"

namespace qfusion::sim::app {

void print_header(std::FILE* out, const ScenarioConfig& sc, const core::EngineConfig& ec) {
  const auto& a = sc.atom;
  const core::AtomModel m(a.atom.wavelength_m, a.atom.half_interrogation_s, a.atom.phi0_rad[0], a.atom.contrast,
                          a.atom.offset);
  const double sigma_q = core::paper_sigma_q(m, a.noise, a.atom.atoms_nominal);
  const auto& c = sc.classical;
  std::fprintf(out, "qfusion-sim run\n");
  std::fprintf(out, "  run        seed %llu, run index %llu, duration %g s\n",
               static_cast<unsigned long long>(sc.seed), static_cast<unsigned long long>(sc.run_index),
               sc.duration_s);
  std::fprintf(out, "  method     mode %s, dual %s, estimate scale factor %s\n", core::to_string(ec.mode),
               a.atom.channels > 1 ? core::to_string(ec.dual) : "n/a (1 channel)",
               ec.filter.estimate_scale_factor ? "yes" : "no");
  std::fprintf(out, "  truth      Gaussian specific force, sigma_a %g m/s^2, critically damped 2nd-order GM, f_c %g Hz\n",
               sc.truth.sigma_a, sc.truth.corner_hz);
  std::fprintf(out, "  classical  %g Hz, white %.3g m/s^2, b_const %s%.3g m/s^2, GM %.3g m/s^2 tau %g s, "
               "scale factor %g ppm, range %g m/s^2\n",
               c.rate_hz, c.white_sigma, c.draw_const_bias ? "drawn, sigma " : "",
               c.draw_const_bias ? c.const_bias_sigma : c.const_bias, c.gm_sigma, c.gm_tau_s, c.scale_factor * 1e6,
               c.range);
  std::fprintf(out, "  atoms      %d channel(s), lambda %g nm, T %g ms, N %g, %g Hz shots, fringe period %.4f m/s^2\n",
               a.atom.channels, a.atom.wavelength_m * 1e9, a.atom.half_interrogation_s * 1e3, a.atom.atoms_nominal,
               1.0 / a.shot_period_s, m.fringe_period());
  std::fprintf(out, "  quantum    noise %s", core::to_string(a.noise.model));
  switch (a.noise.model) {
    case core::QuantumNoise::Acceleration:
      std::fprintf(out, ", sigma_q %.3g m/s^2 (%s)\n", sigma_q,
                   a.noise.sigma_choice == core::SigmaChoice::Paper ? "the paper's stated value"
                                                                    : "1/(k_eff T^2 sqrt N)");
      break;
    case core::QuantumNoise::Projection:
      std::fprintf(out, ", binomial over N atoms (phase noise ~1/sqrt(N) = %.3g rad)\n",
                   1.0 / core::dm::sqrt(a.atom.atoms_nominal));
      break;
    case core::QuantumNoise::Detection:
      std::fprintf(out, ", sigma on S/N %.3g\n", a.noise.detection_sigma);
      break;
  }
  std::fprintf(out, "\n");
}

void print_errors(std::FILE* out, const RunResult& r, double rate_hz) {
  static const char* kNames[kQuantities] = {"a [m/s^2]", "v [m/s]", "p [m]"};
  std::fprintf(out, "Errors against truth (classical-only: Nav1D on raw a_c; fused: engine output)\n");
  std::fprintf(out, "  rms = RMS of the error over every %g Hz sample in (0, t]; at t = the error at the sample at t\n",
               rate_hz);
  std::fprintf(out, "  %-10s %7s  %13s %13s %9s  %14s %14s\n", "quantity", "t [s]", "classical rms", "fused rms",
               "fused/cl", "classical at t", "fused at t");
  for (int q = 0; q < kQuantities; ++q) {
    for (const CheckpointErrors& ce : r.checkpoints) {
      if (!ce.reached) continue;
      const double c = ce.classical[q].rms;
      const double f = ce.fused[q].rms;
      std::fprintf(out, "  %-10s %7g  %13.4e %13.4e %9.4f  %14.4e %14.4e\n", kNames[q], ce.t_s, c, f,
                   c > 0.0 ? f / c : 0.0, ce.classical[q].at, ce.fused[q].at);
    }
  }
  std::fprintf(out, "  final bias: estimated %.4e, true %.4e m/s^2\n\n", r.final_bias_estimate, r.final_bias_truth);
}

void print_fringes(std::FILE* out, const RunResult& r) {
  const FringeSummary& f = r.fringe;
  std::fprintf(out, "Fringe decisions (%llu shots)\n", static_cast<unsigned long long>(f.shots));
  for (int d = 0; d < static_cast<int>(hal::ShotDecision::kCount); ++d) {
    const auto dec = static_cast<hal::ShotDecision>(d);
    std::fprintf(out, "  %-24s %8llu\n", core::to_string(dec), static_cast<unsigned long long>(f.decisions[d]));
  }
  std::fprintf(out, "  wrong (s,n) among accepted %llu  (wrong branch %llu, full-cycle slips %llu)\n",
               static_cast<unsigned long long>(f.wrong), static_cast<unsigned long long>(f.wrong_branch),
               static_cast<unsigned long long>(f.slips));
  std::fprintf(out, "  accepted |a_q - a_eff|: max %.3e m/s^2, rms over right fringes %.3e m/s^2\n",
               f.max_abs_a_error, f.rms_a_error_right);
  if (f.no_truth > 0) {
    std::fprintf(out, "  (%llu shot statuses had no truth record)\n", static_cast<unsigned long long>(f.no_truth));
  }
  const core::EngineCounters& c = r.counters;
  std::fprintf(out,
               "  engine: classical %llu received / %llu accepted, triggers %llu, readouts %llu matched / %llu "
               "received\n",
               static_cast<unsigned long long>(c.classical_received),
               static_cast<unsigned long long>(c.classical_accepted),
               static_cast<unsigned long long>(c.triggers_accepted),
               static_cast<unsigned long long>(c.readouts_matched),
               static_cast<unsigned long long>(c.readouts_received));
}

}  // namespace qfusion::sim::app
