// Engine with two interferometers in quadrature: the switch and weighted
// channel combination, shot by shot against the truth.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <vector>

#include "engine_helpers.hpp"
#include "engine_run.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;
using hal::ShotDecision;

TEST_CASE("engine with two quadrature interferometers", "[engine]") {
  GenConfig g = clean_gen(200.0, 117);
  g.channels = 2;
  g.amp = 1.0;  // sweeps +-16 rad of phase: both channels cross many peaks
  g.freq_hz = 0.01;
  const Generated gen = generate(g);
  const double sq = g.quantum_accel_sigma;
  std::map<std::uint32_t, const ShotTruth*> truth;
  for (const ShotTruth& st : gen.shots) truth[st.seq] = &st;

  for (DualCombine mode : {DualCombine::Switch, DualCombine::Weighted}) {
    DYNAMIC_SECTION((mode == DualCombine::Switch ? "switch" : "weighted")) {
      EngineConfig cfg = known_model_config();
      cfg.atom.channels = 2;
      cfg.atom.phi0_rad[0] = 0.0;
      cfg.atom.phi0_rad[1] = kPi / 2;
      cfg.dual = mode;
      REQUIRE(validate(cfg).ok);
      Run run{cfg};
      run.feed(gen.events);
      run.eng.flush();
      REQUIRE(run.sink.shots.size() == gen.shots.size());
      CHECK(run.eng.counters().readouts_matched == 2 * gen.shots.size());
      std::size_t accepted = 0, both = 0;
      for (std::size_t k = 0; k < run.sink.shots.size(); ++k) {
        const hal::ShotStatus& s = run.sink.shots[k];
        const ShotTruth& st = *truth.at(s.seq);
        INFO("shot " << k << " S0 = " << st.signal[0] << " S1 = " << st.signal[1] << " mask "
                     << static_cast<int>(s.channel_mask) << " decision " << to_string(s.decision));
        if (k >= 10) REQUIRE(s.decision == ShotDecision::Accepted);
        if (s.decision != ShotDecision::Accepted) continue;
        ++accepted;
        if (mode == DualCombine::Switch) {
          // the paper's rule: the channel on the linear part, |S| < sqrt(2)/2
          const int expect = std::fabs(st.signal[0]) < std::fabs(st.signal[1]) ? 0 : 1;
          REQUIRE((s.channel_mask == 1 || s.channel_mask == 2));
          if (std::fabs(std::fabs(st.signal[0]) - std::fabs(st.signal[1])) > 1e-3)
            CHECK(s.channel_mask == (1 << expect));
          const int used = s.channel_mask == 1 ? 0 : 1;
          CHECK(s.a_quantum == Approx(st.a_shot[used]).margin(1e-9));
          CHECK(s.a_quantum_sigma == Approx(sq).epsilon(1e-6));
        } else {
          REQUIRE(s.channel_mask != 0);
          const double c0 = std::sqrt(std::fmax(0.0, 1.0 - st.signal[0] * st.signal[0]));
          const double c1 = std::sqrt(std::fmax(0.0, 1.0 - st.signal[1] * st.signal[1]));
          if (k >= 10 && c0 > 0.3 && c1 > 0.3) CHECK(s.channel_mask == 3);
          if (s.channel_mask == 3) {
            ++both;
            // equal variances (acceleration model): the inverse-variance mean
            CHECK(s.a_quantum == Approx(0.5 * (st.a_shot[0] + st.a_shot[1])).margin(1e-9));
            CHECK(s.a_quantum_sigma == Approx(sq / std::sqrt(2.0)).epsilon(1e-6));
          } else {
            const int used = s.channel_mask == 1 ? 0 : 1;
            CHECK(s.a_quantum == Approx(st.a_shot[used]).margin(1e-9));
            CHECK(s.a_quantum_sigma == Approx(sq).epsilon(1e-6));
          }
        }
      }
      CHECK(accepted >= gen.shots.size() * 95 / 100);
      if (mode == DualCombine::Weighted) CHECK(both > gen.shots.size() / 2);
      const hal::ShotStatus& last = run.sink.shots.back();
      CHECK(std::fabs(last.bias - truth.at(last.seq)->bias) <= 4.0 * last.bias_sigma);
      check_sums(run.eng.counters());
    }
  }
}
