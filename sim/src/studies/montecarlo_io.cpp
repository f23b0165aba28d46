// JSON and CSV of a Monte Carlo study (docs/montecarlo-schema.md).
#include <string>

#include "qfusion/core/counters.hpp"
#include "qfusion/core/dmath.hpp"
#include "qfusion/core/names.hpp"
#include "qfusion/sim/json_writer.hpp"
#include "qfusion/sim/montecarlo.hpp"

namespace qfusion::sim {

namespace {

constexpr const char* kQtyNames[3] = {"accel", "velocity", "position"};

// The smoothed case (CampaignOptions::smooth, docs/montecarlo-schema.md).
void write_smoothed(JsonWriter& j, const StudyConfig& st, const CampaignResult& r) {
  const std::size_t nb = r.bins;
  static constexpr const char* kNames[3] = {"velocity", "position", "bias"};
  j.key("smoothed");
  j.begin_object();
  j.key("runs"); j.value(r.runs - r.smooth_failed);
  j.key("failed_runs"); j.value(r.smooth_failed);
  for (int side = 0; side < 2; ++side) {
    j.key(side == 0 ? "rms" : "sigma");
    j.begin_object();
    for (int q = 0; q < 3; ++q) {
      const int k = (side == 0 ? kSmoothVelocityError : kSmoothVelocitySigma) + q;
      j.key(kNames[q]);
      j.number_array(nb, [&](std::size_t b) { return r.rms_smooth(b, k); });
    }
    j.end_object();
  }
  j.key("checkpoints");
  j.begin_array();
  for (double t : st.checkpoints_s) {
    const std::size_t b = r.bin_at(t);
    if (b >= nb) continue;
    j.begin_object();
    j.key("t_s"); j.value(r.t_s[b]);
    for (int q = 0; q < 3; ++q) {
      j.key((std::string(kNames[q]) + "_rms")); j.value(r.rms_smooth(b, kSmoothVelocityError + q));
      j.key((std::string(kNames[q]) + "_sigma")); j.value(r.rms_smooth(b, kSmoothVelocitySigma + q));
    }
    j.end_object();
  }
  j.end_array();
  j.end_object();
}

void put_case(JsonWriter& j, const CaseConfig& c, const CampaignResult& r, const StudyConfig& st) {
  const ScenarioConfig& sc = c.scenario;
  const core::EngineConfig& ec = c.engine;
  j.begin_object();
  j.key("name"); j.value(c.name);
  j.key("label"); j.value(c.label);
  j.key("mode"); j.value(core::to_string(ec.mode));
  j.key("noise"); j.value(core::to_string(sc.atom.noise.model));
  j.key("sigma"); j.value(core::to_string(sc.atom.noise.sigma_choice));
  j.key("channels"); j.value(static_cast<std::uint64_t>(sc.atom.atom.channels));
  j.key("dual");
  if (sc.atom.atom.channels > 1) {
    j.value(core::to_string(ec.dual));
  } else {
    j.null();
  }
  j.key("estimate_scale_factor"); j.value(ec.filter.estimate_scale_factor);
  j.key("profile"); j.value(profile_str(c.profile));
  if (!c.faults.empty()) {  // only then: cases without faults keep their bytes
    j.key("faults");
    j.begin_array();
    for (const FaultSpec& f : c.faults) j.value(to_spec(f));
    j.end_array();
  }
  j.key("scenario");
  j.begin_object();
  j.key("truth_sigma_a"); j.value(sc.truth.sigma_a);
  j.key("truth_corner_hz"); j.value(sc.truth.corner_hz);
  j.key("classical_white_sigma"); j.value(sc.classical.white_sigma);
  j.key("classical_const_bias"); j.value(sc.classical.const_bias);
  j.key("classical_gm_sigma"); j.value(sc.classical.gm_sigma);
  j.key("classical_gm_tau_s"); j.value(sc.classical.gm_tau_s);
  j.key("classical_scale_factor"); j.value(sc.classical.scale_factor);
  j.key("classical_timestamp_jitter_s"); j.value(sc.classical.timestamp_jitter_s);
  // Only for a sensor other than the 200 Hz ideal sampler (older outputs stay as they were).
  const AntiAliasFilter aa(sc.classical.anti_alias, sc.classical.rate_hz);
  if (sc.classical.rate_hz != kReferenceRateHz || aa.on()) {
    j.key("classical_rate_hz"); j.value(sc.classical.rate_hz);
    j.key("classical_aa_order"); j.value(static_cast<std::uint64_t>(aa.on() ? sc.classical.anti_alias.order : 0));
    j.key("classical_aa_cutoff_hz"); j.value(aa.cutoff_hz());
    j.key("classical_group_delay_s"); j.value(aa.group_delay_s());
  }
  j.key("atoms"); j.value(sc.atom.atom.atoms_nominal);
  j.key("paper_sigma"); j.value(sc.atom.noise.paper_sigma);
  j.key("detection_sigma"); j.value(sc.atom.noise.detection_sigma);
  if (c.profile == ProfileKind::Vibration) {
    j.key("vibration_tones"); j.value(static_cast<std::uint64_t>(c.vibration.tones));
    j.key("vibration_f_min_hz"); j.value(c.vibration.f_min_hz);
    j.key("vibration_f_max_hz"); j.value(c.vibration.f_max_hz);
    j.key("vibration_max_amplitude"); j.value(c.vibration.max_amplitude);
  }
  if (c.profile == ProfileKind::Sled) {
    j.key("sled_accel"); j.value(c.sled.accel);
    j.key("sled_jerk"); j.value(c.sled.jerk);
  }
  j.end_object();
  j.key("runs"); j.value(r.runs);
  const std::size_t nb = r.bins;
  j.key("t_s"); j.number_array(nb, [&](std::size_t b) { return r.t_s[b]; });
  auto qty = [&](const char* k, int base, bool bin) {
    j.key(k);
    j.begin_object();
    for (int q = 0; q < 3; ++q) {
      j.key(kQtyNames[q]);
      j.number_array(nb, [&](std::size_t b) { return bin ? r.rms_bin(b, base + q) : r.rms_at(b, base + q); });
    }
    j.end_object();
  };
  j.key("rms");
  j.begin_object();
  qty("classical", RunBins::kClassicalA, false);
  qty("fused", RunBins::kFusedA, false);
  j.end_object();
  j.key("rms_bin");
  j.begin_object();
  qty("classical", 0, true);
  qty("fused", 3, true);
  j.end_object();
  const bool pred = r.runs > 0;
  j.key("predicted");
  j.begin_object();
  j.key("accel_sigma"); j.number_array(nb, [&](std::size_t b) { return r.rms_at(b, RunBins::kAccelSigma); });
  j.key("bias_sigma"); j.number_array(nb, [&](std::size_t b) { return pred ? r.rms_pred(b, kPredBias) : 0.0; });
  j.key("velocity_sigma"); j.number_array(nb, [&](std::size_t b) { return r.rms_pred(b, kPredVelocity); });
  j.key("position_sigma"); j.number_array(nb, [&](std::size_t b) { return r.rms_pred(b, kPredPosition); });
  j.end_object();
  j.key("bias_error_rms"); j.number_array(nb, [&](std::size_t b) { return r.rms_at(b, RunBins::kBiasError); });
  j.key("checkpoints");
  j.begin_array();
  for (double t : st.checkpoints_s) {
    const std::size_t b = r.bin_at(t);
    if (b >= nb) continue;
    j.begin_object();
    j.key("t_s"); j.value(r.t_s[b]);
    for (int side = 0; side < 2; ++side) {
      j.key(side == 0 ? "classical" : "fused");
      j.begin_object();
      for (int q = 0; q < 3; ++q) {
        j.key(kQtyNames[q]);
        j.value(r.rms_at(b, (side == 0 ? RunBins::kClassicalA : RunBins::kFusedA) + q));
      }
      j.end_object();
    }
    j.key("predicted");
    j.begin_object();
    j.key("accel_sigma"); j.value(r.rms_at(b, RunBins::kAccelSigma));
    j.key("bias_sigma"); j.value(r.rms_pred(b, kPredBias));
    j.key("velocity_sigma"); j.value(r.rms_pred(b, kPredVelocity));
    j.key("position_sigma"); j.value(r.rms_pred(b, kPredPosition));
    j.end_object();
    j.key("bias_error_rms"); j.value(r.rms_at(b, RunBins::kBiasError));
    j.end_object();
  }
  j.end_array();
  if (r.smoothed) write_smoothed(j, st, r);
  const FringeTotals& f = r.fringes;
  j.key("fringes");
  j.begin_object();
  j.key("shots"); j.value(f.shots);
  j.key("decisions");
  j.begin_object();
  for (int d = 0; d < static_cast<int>(hal::ShotDecision::kCount); ++d) {
    j.key(core::to_string(static_cast<hal::ShotDecision>(d)));
    j.value(f.decisions[d]);
  }
  j.end_object();
  j.key("accepted"); j.value(f.accepted);
  j.key("rejected"); j.value(f.rejected);
  j.key("undetected_wrong"); j.value(f.undetected_wrong);
  j.key("undetected_slips"); j.value(f.undetected_slips);
  j.key("undetected_wrong_branch"); j.value(f.undetected_wrong_branch);
  j.key("detected_wrong"); j.value(f.detected_wrong);
  j.key("runs_with_undetected"); j.value(f.runs_with_undetected);
  j.key("max_abs_a_error"); j.value(f.max_abs_a_error);
  j.key("rms_a_error_right"); j.value(f.rms_a_error_right());
  j.end_object();
  j.end_object();
}

}  // namespace

double run_velocity_sigma(std::span<const double> pred, std::size_t b) {
  const std::size_t i = b * kPredFields + kPredVelocity;
  if (i >= pred.size() || !(pred[i] > 0.0)) return 0.0;
  return core::dm::sqrt(pred[i]);
}

std::string study_json(const StudyResult& r, bool run_info, long peak_rss_kb) {
  const StudyConfig& st = r.config;
  JsonWriter j;
  j.begin_object();
  j.key("schema"); j.value("qfusion.montecarlo");
  j.key("schema_version"); j.value(std::uint64_t{1});
  j.key("study"); j.value(st.name);
  j.key("title"); j.value(st.title);
  j.key("campaign_seed"); j.value(st.seed);
  j.key("runs"); j.value(st.runs);
  j.key("duration_s"); j.value(st.duration_s);
  j.key("rate_hz"); j.value(st.cases.empty() ? 200.0 : st.cases[0].scenario.classical.rate_hz);
  j.key("bin_s"); j.value(st.bin_s);
  j.key("checkpoints_s"); j.number_array(st.checkpoints_s.size(), [&](std::size_t i) { return st.checkpoints_s[i]; });
  j.key("cases");
  j.begin_array();
  for (std::size_t i = 0; i < st.cases.size() && i < r.cases.size(); ++i) put_case(j, st.cases[i], r.cases[i], st);
  j.end_array();
  if (run_info) {
    std::uint64_t runs = 0, steps = 0;
    for (const CampaignResult& c : r.cases) {
      runs += c.runs;
      steps += c.classical_samples;
    }
    j.key("run_info");
    j.begin_object();
    j.key("threads"); j.value(static_cast<std::uint64_t>(r.threads));
    j.key("wall_s"); j.value(r.wall_s);
    j.key("runs_per_s"); j.value(r.wall_s > 0.0 ? static_cast<double>(runs) / r.wall_s : 0.0);
    j.key("classical_steps_per_s"); j.value(r.wall_s > 0.0 ? static_cast<double>(steps) / r.wall_s : 0.0);
    j.key("peak_rss_kb");
    if (peak_rss_kb >= 0) {
      j.value(static_cast<std::uint64_t>(peak_rss_kb));
    } else {
      j.null();
    }
    j.end_object();
  }
  j.end_object();
  std::string out = j.take();
  out += '\n';
  return out;
}

std::string study_csv(const StudyResult& r) {
  std::string o =
      "case,t_s,classical_accel,classical_velocity,classical_position,fused_accel,fused_velocity,fused_position,"
      "classical_accel_bin,fused_accel_bin,predicted_accel_sigma,predicted_bias_sigma,predicted_velocity_sigma,"
      "predicted_position_sigma,bias_error_rms\n";
  for (std::size_t i = 0; i < r.cases.size() && i < r.config.cases.size(); ++i) {
    const CampaignResult& c = r.cases[i];
    for (std::size_t b = 0; b < c.bins; ++b) {
      o += r.config.cases[i].name;
      const double v[] = {c.t_s[b],
                          c.rms_at(b, RunBins::kClassicalA), c.rms_at(b, RunBins::kClassicalV),
                          c.rms_at(b, RunBins::kClassicalP), c.rms_at(b, RunBins::kFusedA),
                          c.rms_at(b, RunBins::kFusedV), c.rms_at(b, RunBins::kFusedP),
                          c.rms_bin(b, 0), c.rms_bin(b, 3),
                          c.rms_at(b, RunBins::kAccelSigma), c.rms_pred(b, kPredBias),
                          c.rms_pred(b, kPredVelocity), c.rms_pred(b, kPredPosition),
                          c.rms_at(b, RunBins::kBiasError)};
      for (double x : v) {
        o += ',';
        append_number(o, x);
      }
      o += '\n';
    }
  }
  return o;
}

}  // namespace qfusion::sim
