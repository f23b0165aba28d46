// Stress-study truth profiles (vibration, sled), the batched draws of the
// truth and the classical sensor, the scenario's classical fast path, and
// the classical timestamp jitter.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "qfusion/sim/classical_sensor.hpp"
#include "qfusion/sim/profiles.hpp"
#include "qfusion/sim/scenario.hpp"
#include "qfusion/sim/truth.hpp"

using namespace qfusion;

namespace {

// A profile at rest: a = j = v = p = 0 for all t (the added part alone).
std::unique_ptr<sim::TruthProfile> rest(hal::TimeNs t0) {
  sim::SineTruthConfig c;
  c.amplitude = 0.0;
  return std::make_unique<sim::SineTruth>(c, t0);
}

// v and p by integrating a on a fine grid (composite Simpson of a, then of v),
// to check analytic v and p.
template <class A>
void integrate(A a, double t1, int steps, double& v, double& p) {
  const double h = t1 / steps;
  v = 0.0;
  p = 0.0;
  double vprev = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double t = i * h;
    const double dv = h / 6.0 * (a(t) + 4.0 * a(t + h / 2.0) + a(t + h));
    const double vmid = vprev + h / 24.0 * (5.0 * a(t) + 8.0 * a(t + h / 2.0) - a(t + h));
    v = vprev + dv;
    p += h / 6.0 * (vprev + 4.0 * vmid + v);
    vprev = v;
  }
}

}  // namespace

TEST_CASE("vibration tones: analytic v and p, drawn frequencies and amplitudes", "[sim][profiles]") {
  const hal::TimeNs t0 = 1'000'000'000;
  std::vector<sim::Tone> tones = {{2.0, 7.0, 0.3}, {1.5, 43.0, 2.0}};
  sim::VibrationTruth vt(rest(t0), tones);
  auto a = [&](double t) {
    double s = 0.0;
    for (const auto& k : tones) s += k.amplitude * std::sin(2.0 * M_PI * k.frequency_hz * t + k.phase_rad);
    return s;
  };
  double v = 0.0, p = 0.0;
  integrate(a, 2.0, 20000, v, p);
  const sim::TruthPoint d = vt.added(t0 + 2'000'000'000);
  CHECK(d.a == Approx(a(2.0)).margin(1e-12));
  CHECK(d.v == Approx(v).margin(1e-9));
  CHECK(d.p == Approx(p).margin(1e-9));
  // Through advance(): base (at rest) + tones.
  const hal::TimeNs times[] = {t0 + 5'000'000, t0 + 2'000'000'000};
  sim::TruthPoint out[2];
  vt.advance(times, out);
  CHECK(out[1].v == d.v);
  CHECK(out[1].t == times[1]);
  CHECK(vt.state().p == d.p);

  sim::VibrationConfig cfg;
  for (std::uint64_t seed = 1; seed < 50; ++seed) {
    sim::VibrationTruth r(rest(0), cfg, seed);
    REQUIRE(r.tones().size() == 3);
    double sum = 0.0;
    for (const auto& k : r.tones()) {
      CHECK(k.frequency_hz >= 5.0);
      CHECK(k.frequency_hz <= 50.0);
      sum += k.amplitude;
    }
    CHECK(sum <= 5.0);
  }
}

TEST_CASE("sled: +-50 m/s^2 plateaus, jerk 100 m/s^3, continuous exact a, v, p", "[sim][profiles]") {
  sim::SledConfig cfg;
  sim::SledTruth s(rest(0), cfg, 200.0, 9);
  const auto& seg = s.segments();
  REQUIRE(seg.size() > 6);
  CHECK(seg.back().t0 > 200.0);
  double amax = 0.0;
  for (std::size_t i = 0; i + 1 < seg.size(); ++i) {
    const auto& g = seg[i];
    CHECK((g.jerk == 0.0 || std::abs(g.jerk) == 100.0));
    const double h = seg[i + 1].t0 - g.t0;
    // The next segment starts where this one ends.
    CHECK(seg[i + 1].a0 == Approx(g.a0 + g.jerk * h).margin(1e-9));
    CHECK(seg[i + 1].v0 == Approx(g.v0 + g.a0 * h + g.jerk * h * h / 2).margin(1e-9));
    amax = std::max(amax, std::abs(seg[i + 1].a0));
  }
  CHECK(amax == Approx(50.0));
  // v and p against numerical integration of a over the first 60 s.
  auto a = [&](double t) { return s.added(static_cast<hal::TimeNs>(std::llround(t * 1e9))).a; };
  double v = 0.0, p = 0.0;
  integrate(a, 60.0, 600000, v, p);
  const sim::TruthPoint d = s.added(60'000'000'000);
  CHECK(d.v == Approx(v).margin(1e-6));
  CHECK(d.p == Approx(p).margin(1e-4));
  // advance() walks the segments forward and adds the base.
  std::vector<hal::TimeNs> times;
  for (int k = 1; k <= 4000; ++k) times.push_back(static_cast<hal::TimeNs>(k) * 15'000'000);
  std::vector<sim::TruthPoint> out(times.size());
  s.advance(times, out);
  for (std::size_t i = 0; i < times.size(); i += 97) CHECK(out[i].a == s.added(times[i]).a);
}

TEST_CASE("batched truth and classical draws equal the one-at-a-time sequence", "[sim][profiles]") {
  // Truth: advance() over times with repeats and odd steps against step_to().
  sim::GaussMarkovTruthConfig tc;
  sim::GaussMarkovTruth a(tc, 0, 42), b(tc, 0, 42);
  std::vector<hal::TimeNs> times;
  hal::TimeNs t = 0;
  for (int k = 0; k < 1500; ++k) {
    t += (k % 7 == 3) ? 0 : ((k % 11 == 5) ? 1'300'000 : 5'000'000);
    times.push_back(t);
  }
  std::vector<sim::TruthPoint> out(times.size());
  a.advance(times, out);
  for (std::size_t i = 0; i < times.size(); ++i) {
    const sim::TruthPoint& q = b.step_to(times[i]);
    REQUIRE(out[i].a == q.a);
    REQUIRE(out[i].v == q.v);
    REQUIRE(out[i].p == q.p);
  }
  // Classical: sample_block and prepare/take against sample().
  sim::ClassicalSensorConfig cc;
  sim::ClassicalSensor s1(cc, 5'000'000, 7, 8), s2(cc, 5'000'000, 7, 8), s3(cc, 5'000'000, 7, 8);
  std::vector<double> in(700);
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = std::sin(0.01 * static_cast<double>(i));
  std::vector<sim::ClassicalSensor::Reading> blk(in.size());
  s1.sample_block(in.data(), in.size(), blk.data());
  std::size_t i3 = 0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const auto r = s2.sample(in[i]);
    REQUIRE(blk[i].accel == r.accel);
    REQUIRE(blk[i].bias == r.bias);
    if (i % 256 == 0) s3.prepare(std::min<std::size_t>(256, in.size() - i));
    REQUIRE(s3.take(in[i3++]).accel == r.accel);
  }
}

TEST_CASE("scenario: the classical fast path emits what next() emits", "[sim][profiles]") {
  sim::ScenarioConfig cfg;
  cfg.duration_s = 12.0;
  cfg.atom.atom.channels = 2;
  sim::Scenario x(cfg), y(cfg);
  hal::InputEvent ev{};
  std::uint64_t n = 0;
  for (;;) {
    const auto run = y.classical_run();
    if (!run.empty()) {
      for (const auto& ct : run) {
        REQUIRE(x.next(ev));
        REQUIRE(ev.kind == hal::InputEvent::Kind::Classical);
        REQUIRE(ev.classical.t == ct.t_stamp);
        REQUIRE(ev.classical.accel == ct.accel);
        REQUIRE(ev.classical.seq == ct.seq);
        ++n;
      }
      y.consume_classical(run.size());
      REQUIRE(y.last_classical().seq == x.last_classical().seq);
      REQUIRE(y.clock().now() == x.clock().now());
      continue;
    }
    hal::InputEvent e2{};
    const bool more = y.next(e2);
    REQUIRE(x.next(ev) == more);
    if (!more) break;
    REQUIRE(ev.kind == e2.kind);
    REQUIRE(ev.kind != hal::InputEvent::Kind::Classical);
  }
  CHECK(n == x.classical_total());
}

TEST_CASE("classical timestamp jitter: within +-jitter, mean 0, truth times untouched", "[sim][profiles]") {
  sim::ScenarioConfig cfg;
  cfg.duration_s = 200.0;
  cfg.classical.timestamp_jitter_s = 1e-3;
  sim::Scenario sc(cfg);
  hal::InputEvent ev{};
  double s1 = 0.0, s2 = 0.0;
  std::uint64_t n = 0;
  hal::TimeNs last = -1;
  while (sc.next(ev)) {
    if (ev.kind != hal::InputEvent::Kind::Classical) continue;
    const auto& ct = sc.last_classical();
    const double d = static_cast<double>(ct.t_stamp - ct.t);
    REQUIRE(std::abs(d) <= 1e6);
    REQUIRE(ct.t == static_cast<hal::TimeNs>(ct.seq) * 5'000'000);
    REQUIRE(ev.classical.t > last);  // stamps stay increasing (jitter < period / 2)
    last = ev.classical.t;
    s1 += d;
    s2 += d * d;
    ++n;
  }
  // Uniform on +-1 ms: mean 0 (SE 1e6 / sqrt(3 n)), variance 1e12 / 3 (SE 1e12 sqrt(4 / 45 / n)).
  const double dn = static_cast<double>(n);
  CHECK(std::abs(s1 / dn) < 5.0 * 1e6 / std::sqrt(3.0 * dn));
  CHECK(std::abs(s2 / dn - 1e12 / 3.0) < 5.0 * 1e12 * std::sqrt(4.0 / 45.0 / dn));
  sim::ScenarioConfig bad = cfg;
  bad.classical.timestamp_jitter_s = 3e-3;
  CHECK_FALSE(sim::validate(bad).ok);
  CHECK(std::string(sim::validate(bad).field) == "classical.timestamp_jitter_s");
}
