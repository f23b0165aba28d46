// JSON and CSV of a Monte Carlo study (docs/montecarlo-schema.md).
#include <charconv>
#include <cstdio>
#include <string>

#include "qfusion/core/counters.hpp"
#include "qfusion/core/dmath.hpp"
#include "qfusion/sim/montecarlo.hpp"

namespace qfusion::sim {

namespace {

// Shortest round-trip form; NaN and infinities as null.
void put_num(std::string& o, double x) {
  if (!core::dm::is_finite(x)) {
    o += "null";
    return;
  }
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  o.append(buf, r.ptr);
}
void put_num(std::string& o, std::uint64_t x) { o += std::to_string(x); }

void put_str(std::string& o, const std::string& s) {
  o += '"';
  for (char ch : s) {
    if (ch == '"' || ch == '\\') {
      o += '\\';
      o += ch;
    } else if (static_cast<unsigned char>(ch) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(ch)));
      o += buf;
    } else {
      o += ch;
    }
  }
  o += '"';
}

class Json {
 public:
  std::string out;

  void open(char c) {
    item();
    out += c;
    first_ = true;
    ++depth_;
  }
  void close(char c) {
    --depth_;
    if (!first_) newline();
    out += c;
    first_ = false;
  }
  void key(const char* k) {
    item();
    put_str(out, k);
    out += ": ";
    after_key_ = true;
  }
  void num(double x) {
    item();
    put_num(out, x);
  }
  void num(std::uint64_t x) {
    item();
    put_num(out, x);
  }
  void str(const std::string& s) {
    item();
    put_str(out, s);
  }
  void boolean(bool b) {
    item();
    out += b ? "true" : "false";
  }
  void null() {
    item();
    out += "null";
  }
  // An array of numbers on one line.
  template <class F>
  void array(std::size_t n, F f) {
    item();
    out += '[';
    for (std::size_t i = 0; i < n; ++i) {
      if (i) out += ", ";
      put_num(out, f(i));
    }
    out += ']';
  }

 private:
  void newline() {
    out += '\n';
    out.append(static_cast<std::size_t>(2 * depth_), ' ');
  }
  void item() {
    if (after_key_) {
      after_key_ = false;
      return;
    }
    if (depth_ > 0) {
      if (!first_) out += ',';
      newline();
    }
    first_ = false;
  }
  int depth_ = 0;
  bool first_ = true;
  bool after_key_ = false;
};

constexpr const char* kQtyNames[3] = {"accel", "velocity", "position"};

void put_case(Json& j, const CaseConfig& c, const CampaignResult& r, const StudyConfig& st) {
  const ScenarioConfig& sc = c.scenario;
  const core::EngineConfig& ec = c.engine;
  j.open('{');
  j.key("name"); j.str(c.name);
  j.key("label"); j.str(c.label);
  j.key("mode"); j.str(mode_str(ec.mode));
  j.key("noise"); j.str(noise_str(sc.atom.noise.model));
  j.key("sigma"); j.str(sigma_str(sc.atom.noise.sigma_choice));
  j.key("channels"); j.num(static_cast<std::uint64_t>(sc.atom.atom.channels));
  j.key("dual");
  if (sc.atom.atom.channels > 1) {
    j.str(dual_str(ec.dual));
  } else {
    j.null();
  }
  j.key("estimate_scale_factor"); j.boolean(ec.filter.estimate_scale_factor);
  j.key("profile"); j.str(profile_str(c.profile));
  j.key("scenario");
  j.open('{');
  j.key("truth_sigma_a"); j.num(sc.truth.sigma_a);
  j.key("truth_corner_hz"); j.num(sc.truth.corner_hz);
  j.key("classical_white_sigma"); j.num(sc.classical.white_sigma);
  j.key("classical_const_bias"); j.num(sc.classical.const_bias);
  j.key("classical_gm_sigma"); j.num(sc.classical.gm_sigma);
  j.key("classical_gm_tau_s"); j.num(sc.classical.gm_tau_s);
  j.key("classical_scale_factor"); j.num(sc.classical.scale_factor);
  j.key("classical_timestamp_jitter_s"); j.num(sc.classical.timestamp_jitter_s);
  j.key("atoms"); j.num(sc.atom.atom.atoms_nominal);
  j.key("paper_sigma"); j.num(sc.atom.noise.paper_sigma);
  j.key("detection_sigma"); j.num(sc.atom.noise.detection_sigma);
  if (c.profile == ProfileKind::Vibration) {
    j.key("vibration_tones"); j.num(static_cast<std::uint64_t>(c.vibration.tones));
    j.key("vibration_f_min_hz"); j.num(c.vibration.f_min_hz);
    j.key("vibration_f_max_hz"); j.num(c.vibration.f_max_hz);
    j.key("vibration_max_amplitude"); j.num(c.vibration.max_amplitude);
  }
  if (c.profile == ProfileKind::Sled) {
    j.key("sled_accel"); j.num(c.sled.accel);
    j.key("sled_jerk"); j.num(c.sled.jerk);
  }
  j.close('}');
  j.key("runs"); j.num(r.runs);
  const std::size_t nb = r.bins;
  j.key("t_s"); j.array(nb, [&](std::size_t b) { return r.t_s[b]; });
  auto qty = [&](const char* k, int base, bool bin) {
    j.key(k);
    j.open('{');
    for (int q = 0; q < 3; ++q) {
      j.key(kQtyNames[q]);
      j.array(nb, [&](std::size_t b) { return bin ? r.rms_bin(b, base + q) : r.rms_at(b, base + q); });
    }
    j.close('}');
  };
  j.key("rms");
  j.open('{');
  qty("classical", RunBins::kClassicalA, false);
  qty("fused", RunBins::kFusedA, false);
  j.close('}');
  j.key("rms_bin");
  j.open('{');
  qty("classical", 0, true);
  qty("fused", 3, true);
  j.close('}');
  const bool pred = r.runs > 0;
  j.key("predicted");
  j.open('{');
  j.key("accel_sigma"); j.array(nb, [&](std::size_t b) { return r.rms_at(b, RunBins::kAccelSigma); });
  j.key("bias_sigma"); j.array(nb, [&](std::size_t b) { return pred ? r.rms_pred(b, kPredBias) : 0.0; });
  j.key("velocity_sigma"); j.array(nb, [&](std::size_t b) { return r.rms_pred(b, kPredVelocity); });
  j.key("position_sigma"); j.array(nb, [&](std::size_t b) { return r.rms_pred(b, kPredPosition); });
  j.close('}');
  j.key("bias_error_rms"); j.array(nb, [&](std::size_t b) { return r.rms_at(b, RunBins::kBiasError); });
  j.key("checkpoints");
  j.open('[');
  for (double t : st.checkpoints_s) {
    const std::size_t b = r.bin_at(t);
    if (b >= nb) continue;
    j.open('{');
    j.key("t_s"); j.num(r.t_s[b]);
    for (int side = 0; side < 2; ++side) {
      j.key(side == 0 ? "classical" : "fused");
      j.open('{');
      for (int q = 0; q < 3; ++q) {
        j.key(kQtyNames[q]);
        j.num(r.rms_at(b, (side == 0 ? RunBins::kClassicalA : RunBins::kFusedA) + q));
      }
      j.close('}');
    }
    j.key("predicted");
    j.open('{');
    j.key("accel_sigma"); j.num(r.rms_at(b, RunBins::kAccelSigma));
    j.key("bias_sigma"); j.num(r.rms_pred(b, kPredBias));
    j.key("velocity_sigma"); j.num(r.rms_pred(b, kPredVelocity));
    j.key("position_sigma"); j.num(r.rms_pred(b, kPredPosition));
    j.close('}');
    j.key("bias_error_rms"); j.num(r.rms_at(b, RunBins::kBiasError));
    j.close('}');
  }
  j.close(']');
  const FringeTotals& f = r.fringes;
  j.key("fringes");
  j.open('{');
  j.key("shots"); j.num(f.shots);
  j.key("decisions");
  j.open('{');
  for (int d = 0; d < static_cast<int>(hal::ShotDecision::kCount); ++d) {
    j.key(core::to_string(static_cast<hal::ShotDecision>(d)));
    j.num(f.decisions[d]);
  }
  j.close('}');
  j.key("accepted"); j.num(f.accepted);
  j.key("rejected"); j.num(f.rejected);
  j.key("undetected_wrong"); j.num(f.undetected_wrong);
  j.key("undetected_slips"); j.num(f.undetected_slips);
  j.key("undetected_wrong_branch"); j.num(f.undetected_wrong_branch);
  j.key("detected_wrong"); j.num(f.detected_wrong);
  j.key("runs_with_undetected"); j.num(f.runs_with_undetected);
  j.key("max_abs_a_error"); j.num(f.max_abs_a_error);
  j.key("rms_a_error_right"); j.num(f.rms_a_error_right());
  j.close('}');
  j.close('}');
}

}  // namespace

std::string study_json(const StudyResult& r, bool run_info, long peak_rss_kb) {
  const StudyConfig& st = r.config;
  Json j;
  j.open('{');
  j.key("schema"); j.str("qfusion.montecarlo");
  j.key("schema_version"); j.num(std::uint64_t{1});
  j.key("study"); j.str(st.name);
  j.key("title"); j.str(st.title);
  j.key("campaign_seed"); j.num(st.seed);
  j.key("runs"); j.num(st.runs);
  j.key("duration_s"); j.num(st.duration_s);
  j.key("rate_hz"); j.num(st.cases.empty() ? 200.0 : st.cases[0].scenario.classical.rate_hz);
  j.key("bin_s"); j.num(st.bin_s);
  j.key("checkpoints_s"); j.array(st.checkpoints_s.size(), [&](std::size_t i) { return st.checkpoints_s[i]; });
  j.key("cases");
  j.open('[');
  for (std::size_t i = 0; i < st.cases.size() && i < r.cases.size(); ++i) put_case(j, st.cases[i], r.cases[i], st);
  j.close(']');
  if (run_info) {
    std::uint64_t runs = 0, steps = 0;
    for (const CampaignResult& c : r.cases) {
      runs += c.runs;
      steps += c.classical_samples;
    }
    j.key("run_info");
    j.open('{');
    j.key("threads"); j.num(static_cast<std::uint64_t>(r.threads));
    j.key("wall_s"); j.num(r.wall_s);
    j.key("runs_per_s"); j.num(r.wall_s > 0.0 ? static_cast<double>(runs) / r.wall_s : 0.0);
    j.key("classical_steps_per_s"); j.num(r.wall_s > 0.0 ? static_cast<double>(steps) / r.wall_s : 0.0);
    j.key("peak_rss_kb");
    if (peak_rss_kb >= 0) {
      j.num(static_cast<std::uint64_t>(peak_rss_kb));
    } else {
      j.null();
    }
    j.close('}');
  }
  j.close('}');
  j.out += '\n';
  return j.out;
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
        put_num(o, x);
      }
      o += '\n';
    }
  }
  return o;
}

}  // namespace qfusion::sim
