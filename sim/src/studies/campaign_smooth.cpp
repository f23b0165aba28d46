#include "campaign_smooth.hpp"

#include "qfusion/smoother/rts_smoother.hpp"

namespace qfusion::sim {

namespace {

enum Extra : int { kTrueV = 0, kTrueP = 1, kTrueBias = 2 };

class BinSink final : public smoother::SmoothedSink {
 public:
  BinSink(hal::TimeNs t_start, hal::TimeNs bin_ns, std::size_t nbins, std::vector<double>& out)
      : t_start_(t_start), bin_ns_(bin_ns), nbins_(nbins), out_(out) {}
  void on_smoothed(const smoother::SmoothedSample& s) override {
    while (next_ < nbins_ && s.t_ns - t_start_ >= static_cast<hal::TimeNs>(next_ + 1) * bin_ns_) {
      double* o = &out_[next_ * kSmoothFields];
      o[kSmoothVelocityError] = s.velocity - s.extra[kTrueV];
      o[kSmoothPositionError] = s.position - s.extra[kTrueP];
      o[kSmoothBiasError] = s.bias - s.extra[kTrueBias];
      o[kSmoothVelocitySigma] = s.velocity_sigma;
      o[kSmoothPositionSigma] = s.position_sigma;
      o[kSmoothBiasSigma] = s.bias_sigma;
      ++next_;
    }
  }

 private:
  hal::TimeNs t_start_, bin_ns_;
  std::size_t nbins_;
  std::vector<double>& out_;
  std::size_t next_ = 0;
};

}  // namespace

SmoothFeed::SmoothFeed(RunObserver& inner) : inner_(inner) {}

bool SmoothFeed::open() {
  std::string err;
  return rec_.open(err, 3);
}

void SmoothFeed::on_sample(const SampleRecord& r) {
  inner_.on_sample(r);
  if (r.fused == nullptr || r.truth == nullptr) return;
  const double truth[3] = {r.truth->v, r.truth->p, r.truth->bias};
  const hal::FusedOutput& o = *r.fused;
  rec_.on_sample(o.t, o.accel * (1.0 + o.scale_factor) + o.bias, truth, 3);
}

bool smooth_run_bins(const SmoothFeed& feed, const core::EngineConfig& cfg, hal::TimeNs t_start, hal::TimeNs bin_ns,
                     std::size_t nbins, std::vector<double>& out) {
  out.assign(nbins * kSmoothFields, 0.0);
  BinSink sink(t_start, bin_ns, nbins, out);
  const smoother::SmoothResult r =
      smoother::smooth_session(const_cast<SmoothFeed&>(feed).recorder(), smoother::smoother_config(cfg), sink);
  if (!r.ok) out.assign(nbins * kSmoothFields, 0.0);
  return r.ok;
}

}  // namespace qfusion::sim
