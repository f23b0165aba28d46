#include "qfusion/sim/allan_study.hpp"

#include <cmath>

namespace qfusion::sim {

namespace {

class AllanObserver final : public RunObserver {
 public:
  AllanObserver(double tau0, std::size_t capacity, const std::function<void(double)>& progress)
      : classical(tau0, capacity), fused(tau0, capacity), progress_(progress) {}

  void on_sample(const SampleRecord& r) override {
    classical.push(r.truth->accel - r.truth->a);
    fused.push(r.fused->accel - r.truth->a);
  }
  void on_progress(double f) override {
    if (progress_) progress_(f);
  }

  AllanAccumulator classical;
  AllanAccumulator fused;

 private:
  const std::function<void(double)>& progress_;
};

AllanCurve curve_of(const AllanAccumulator& acc) {
  AllanCurve c{};
  c.mean = acc.mean();
  c.samples = acc.size();
  // Octaves up to a quarter of the record (at least four independent block
  // pairs, edf >= ~3): the last ones of octaves() rest on one or two.
  std::vector<std::uint64_t> ms;
  for (std::uint64_t m : acc.octaves(2)) {
    if (4 * m <= acc.size()) ms.push_back(m);
  }
  c.points = acc.evaluate(ms);
  c.readout = allan_readout(c.points);
  return c;
}

}  // namespace

AllanStudyResult run_allan_study(ScenarioConfig sc, const core::EngineConfig& engine_base,
                                 const std::function<void(double)>& progress) {
  sc.truth.sigma_a = 0.0;
  const core::EngineConfig ec = engine_config(sc, engine_base);
  const double tau0 = 1.0 / sc.classical.rate_hz;
  const auto capacity = static_cast<std::size_t>(std::floor(sc.duration_s * sc.classical.rate_hz)) + 2;
  AllanObserver obs(tau0, capacity, progress);
  RunOptions opt{};
  opt.observer = &obs;
  opt.checkpoints_s = {10.0, 100.0, 1000.0, 3600.0, sc.duration_s};
  AllanStudyResult r{};
  r.run = run_scenario(sc, ec, opt);
  r.duration_s = sc.duration_s;
  r.tau0_s = tau0;
  r.classical = curve_of(obs.classical);
  r.fused = curve_of(obs.fused);
  return r;
}

}  // namespace qfusion::sim
