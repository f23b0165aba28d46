// ClassicalRing: sensitivity-weighted window prediction and the ring itself.
//
// The reference below integrates (1/T^2) * int_0^2T g(tau) L(t0 + tau) dtau
// with L the linear interpolant of the samples, by Simpson's rule on every
// piece between breakpoints (sample times, t0, t0 + T, t0 + 2T): on each
// piece g and L are linear, the integrand quadratic, so Simpson is exact.
// It is evaluated in long double, independently of core/.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "qfusion/core/classical_window.hpp"
#include "rng.hpp"

using namespace qfusion::core;
using qfusion::hal::TimeNs;
using qfusion::testsupport::Rng;

namespace {

using LD = long double;
constexpr TimeNs kT = 1'000'000;  // 1 ms
constexpr TimeNs kTwoT = 2 * kT;
constexpr TimeNs kMaxGap = 100'000'000;

struct Pt {
  TimeNs t;
  double a;
};

LD interp(const std::vector<Pt>& s, LD t) {
  for (std::size_t i = 0; i + 1 < s.size(); ++i) {
    const LD ta = static_cast<LD>(s[i].t), tb = static_cast<LD>(s[i + 1].t);
    if (t >= ta && t <= tb) {
      const LD w = (t - ta) / (tb - ta);
      return static_cast<LD>(s[i].a) * (1 - w) + static_cast<LD>(s[i + 1].a) * w;
    }
  }
  return std::numeric_limits<LD>::quiet_NaN();
}

double reference(const std::vector<Pt>& s, TimeNs t0) {
  std::vector<LD> bp = {static_cast<LD>(t0), static_cast<LD>(t0 + kT), static_cast<LD>(t0 + kTwoT)};
  for (const Pt& p : s) {
    if (p.t > t0 && p.t < t0 + kTwoT) bp.push_back(static_cast<LD>(p.t));
  }
  std::sort(bp.begin(), bp.end());
  const LD T = static_cast<LD>(kT);
  auto f = [&](LD t) {
    const LD tau = t - static_cast<LD>(t0);
    const LD g = tau <= T ? tau : 2 * T - tau;
    return g * interp(s, t);
  };
  LD sum = 0;
  for (std::size_t i = 0; i + 1 < bp.size(); ++i) {
    const LD u = bp[i], v = bp[i + 1];
    if (v <= u) continue;
    sum += (v - u) / 6 * (f(u) + 4 * f((u + v) / 2) + f(v));
  }
  return static_cast<double>(sum / (T * T));
}

// Reference weights: the functional applied to each hat function.
double reference_weight_sq(const std::vector<Pt>& s, TimeNs t0) {
  double sum = 0.0;
  for (std::size_t j = 0; j < s.size(); ++j) {
    std::vector<Pt> e = s;
    for (std::size_t i = 0; i < e.size(); ++i) e[i].a = (i == j) ? 1.0 : 0.0;
    const double w = reference(e, t0);
    sum += w * w;
  }
  return sum;
}

ClassicalRing ring_of(const std::vector<Pt>& s) {
  ClassicalRing r;
  for (const Pt& p : s) r.push(BufferedSample{p.t, p.a, true});
  return r;
}

// Sample times: 200 Hz grid, or dense with random spacing in [0.2, 0.9] ms.
std::vector<TimeNs> times(Rng& rng, bool dense, TimeNs start, int n) {
  std::vector<TimeNs> t;
  TimeNs x = start;
  for (int i = 0; i < n; ++i) {
    t.push_back(x);
    x += dense ? static_cast<TimeNs>(rng.integer(200'000, 900'000)) : 5'000'000;
  }
  return t;
}

}  // namespace

TEST_CASE("predict_window is exact for constant and linear acceleration", "[window]") {
  Rng rng(41);
  for (int trial = 0; trial < 400; ++trial) {
    const bool dense = trial % 2 == 1;
    const std::vector<TimeNs> ts = times(rng, dense, 1'000'000'000 + rng.integer(0, 1000), 60);
    // window fully inside the sampled span, anywhere (also starting on a sample)
    TimeNs t0 = static_cast<TimeNs>(rng.integer(ts[3], ts[40]));
    if (trial % 10 == 0) t0 = ts[10];
    const double c = rng.uniform(-1500.0, 1500.0);
    const double beta = rng.uniform(-200.0, 200.0);  // m/s^3
    std::vector<Pt> cst, lin;
    for (TimeNs t : ts) {
      cst.push_back({t, c});
      lin.push_back({t, c + beta * static_cast<double>(t - ts[0]) * 1e-9});
    }
    const WindowPrediction pc = ring_of(cst).predict_window(t0, kTwoT, kMaxGap);
    REQUIRE(pc.ok);
    // weights sum to 1: a constant comes back to rounding
    REQUIRE(pc.accel == Approx(c).epsilon(1e-14).margin(1e-12));
    // linear: the symmetric triangle averages a line to its value at the centre
    const double centre = c + beta * static_cast<double>(t0 + kT - ts[0]) * 1e-9;
    const WindowPrediction pl = ring_of(lin).predict_window(t0, kTwoT, kMaxGap);
    REQUIRE(pl.ok);
    INFO("trial " << trial << " dense " << dense);
    REQUIRE(pl.accel == Approx(centre).epsilon(1e-13).margin(1e-11));
    // the noise factor is the same for any values
    REQUIRE(pl.weight_sq_sum == Approx(pc.weight_sq_sum).epsilon(1e-12));
    REQUIRE(pc.weight_sq_sum > 0.0);
    REQUIRE(pc.weight_sq_sum <= 1.0 + 1e-12);
  }
}

TEST_CASE("predict_window matches the reference integral for arbitrary samples", "[window]") {
  Rng rng(42);
  for (int trial = 0; trial < 300; ++trial) {
    const bool dense = trial % 3 != 0;
    const std::vector<TimeNs> ts = times(rng, dense, 5'000'000'000, 40);
    const TimeNs t0 = static_cast<TimeNs>(rng.integer(ts[2], ts[25]));
    std::vector<Pt> s;
    for (TimeNs t : ts) s.push_back({t, rng.normal(0.0, 3.0)});
    const WindowPrediction p = ring_of(s).predict_window(t0, kTwoT, kMaxGap);
    REQUIRE(p.ok);
    REQUIRE(p.accel == Approx(reference(s, t0)).margin(1e-12));
    REQUIRE(p.weight_sq_sum == Approx(reference_weight_sq(s, t0)).epsilon(1e-10));
  }
}

TEST_CASE("predict_window error for a quadratic is within the interpolation bound", "[window]") {
  // a(t) = q (t - tc)^2. The sensitivity-weighted truth is
  //   (1/T^2) int_{-T}^{T} (T - |u|) q (m + u)^2 du = q (m^2 + T^2/6),  m = t0 + T - tc.
  // Linear interpolation of a convex function overestimates it by
  // q (t - t_i)(t_{i+1} - t) <= q h^2 / 4 (= h^2 max|a''| / 8), and the weights
  // are non-negative with sum 1, so 0 <= pred - truth <= q h_max^2 / 4.
  Rng rng(43);
  for (int trial = 0; trial < 300; ++trial) {
    const bool dense = trial % 2 == 0;
    const std::vector<TimeNs> ts = times(rng, dense, 2'000'000'000, 40);
    const TimeNs t0 = static_cast<TimeNs>(rng.integer(ts[2], ts[25]));
    const double q = rng.uniform(1.0, 1e4);  // m/s^4
    const TimeNs tc = t0 + static_cast<TimeNs>(rng.integer(-3'000'000, 3'000'000));
    std::vector<Pt> s;
    double h_max = 0.0;
    for (std::size_t i = 0; i < ts.size(); ++i) {
      const double x = static_cast<double>(ts[i] - tc) * 1e-9;
      s.push_back({ts[i], q * x * x});
      // gaps that touch the window
      if (i + 1 < ts.size() && ts[i + 1] > t0 && ts[i] < t0 + kTwoT)
        h_max = std::fmax(h_max, static_cast<double>(ts[i + 1] - ts[i]) * 1e-9);
    }
    const double m = static_cast<double>(t0 + kT - tc) * 1e-9;
    const double truth = q * (m * m + 1e-6 / 6.0);
    const WindowPrediction p = ring_of(s).predict_window(t0, kTwoT, kMaxGap);
    REQUIRE(p.ok);
    const double err = p.accel - truth;
    const double bound = q * h_max * h_max / 4.0;
    const double round = 1e-15 * (std::fabs(truth) + bound) * 8.0;
    INFO("trial " << trial << ": err " << err << ", bound " << bound);
    REQUIRE(err >= -round);
    REQUIRE(err <= bound + round);
    REQUIRE(p.accel == Approx(reference(s, t0)).epsilon(1e-12).margin(1e-15));
  }
}

TEST_CASE("weight_sq_sum for a window between two samples", "[window]") {
  // Window [t0, t0 + 2T] inside (t_a, t_b): the prediction is the interpolant
  // at the centre t_c = t0 + T, with weights w_a = (t_b - t_c)/h, w_b = (t_c - t_a)/h.
  const TimeNs ta = 10'000'000'000, tb = ta + 5'000'000;
  for (TimeNs off : {TimeNs{0}, TimeNs{500'000}, TimeNs{1'500'000}, TimeNs{3'000'000}}) {
    const TimeNs t0 = ta + off;
    const double h = 5e6;
    const double tcen = static_cast<double>(t0 + kT - ta);
    const double wa = (h - tcen) / h, wb = tcen / h;
    const std::vector<Pt> s = {{ta - 5'000'000, 7.0}, {ta, 1.0}, {tb, 3.0}, {tb + 5'000'000, -4.0}};
    const WindowPrediction p = ring_of(s).predict_window(t0, kTwoT, kMaxGap);
    INFO("offset " << off);
    REQUIRE(p.ok);
    CHECK(p.accel == Approx(wa * 1.0 + wb * 3.0).epsilon(1e-14));
    CHECK(p.weight_sq_sum == Approx(wa * wa + wb * wb).epsilon(1e-14));
  }
  // centred: 0.5 / 0.5
  const std::vector<Pt> s = {{0, 1.0}, {5'000'000, 3.0}};
  const WindowPrediction p = ring_of(s).predict_window(1'500'000, kTwoT, kMaxGap);
  REQUIRE(p.ok);
  CHECK(p.weight_sq_sum == Approx(0.5).epsilon(1e-14));
  CHECK(p.accel == Approx(2.0).epsilon(1e-14));
}

TEST_CASE("predict_window fails when not bracketed, across a gap, or on an invalid sample", "[window]") {
  std::vector<Pt> s;
  for (int i = 0; i < 20; ++i) s.push_back({1'000'000'000 + i * 5'000'000, 1.0 + i});
  const ClassicalRing r = ring_of(s);
  const TimeNs first = s.front().t, last = s.back().t;
  CHECK(r.predict_window(first + 1'000'000, kTwoT, kMaxGap).ok);
  CHECK_FALSE(r.predict_window(first - 1'000'000, kTwoT, kMaxGap).ok);   // starts before the oldest
  CHECK_FALSE(r.predict_window(last - 1'000'000, kTwoT, kMaxGap).ok);    // ends after the newest
  CHECK_FALSE(r.predict_window(last + 1'000'000, kTwoT, kMaxGap).ok);
  CHECK(r.predict_window(last - 3'000'000, kTwoT, kMaxGap).ok);

  // A gap of 150 ms around the window: refused with max_gap 100 ms, used with 200 ms.
  const std::vector<Pt> g = {{0, 1.0}, {5'000'000, 1.0}, {155'000'000, 2.0}, {160'000'000, 2.0}};
  const ClassicalRing rg = ring_of(g);
  CHECK_FALSE(rg.predict_window(80'000'000, kTwoT, 100'000'000).ok);
  const WindowPrediction pg = rg.predict_window(80'000'000, kTwoT, 200'000'000);
  CHECK(pg.ok);
  CHECK(pg.accel == Approx(1.0 + (81e6 - 5e6) / 150e6).epsilon(1e-13));
  // The gap elsewhere does not matter.
  CHECK(rg.predict_window(156'000'000, kTwoT, 100'000'000).ok);

  // Invalid samples: refused when used, ignored when not.
  for (std::size_t bad : {std::size_t{9}, std::size_t{10}, std::size_t{5}}) {
    ClassicalRing ri;
    for (std::size_t i = 0; i < s.size(); ++i) ri.push(BufferedSample{s[i].t, s[i].a, i != bad});
    const TimeNs t0 = s[9].t + 1'500'000;  // window between samples 9 and 10
    INFO("invalid sample " << bad);
    CHECK(ri.predict_window(t0, kTwoT, kMaxGap).ok == (bad == 5));
  }
  // dense samples: an invalid one inside the window
  ClassicalRing rd;
  for (int i = 0; i < 40; ++i) rd.push(BufferedSample{i * 400'000, 1.0, i != 12});
  CHECK_FALSE(rd.predict_window(4'500'000, kTwoT, kMaxGap).ok);  // [4.5, 6.5] ms holds 4.8 ms
  CHECK(rd.predict_window(8'100'000, kTwoT, kMaxGap).ok);
  // empty ring
  ClassicalRing empty;
  CHECK_FALSE(empty.predict_window(0, kTwoT, kMaxGap).ok);
  CHECK_FALSE(empty.nearest(0, kMaxGap).ok);
}

TEST_CASE("ClassicalRing wraps around after kCapacity pushes", "[window]") {
  ClassicalRing r;
  const std::size_t n = 2 * ClassicalRing::kCapacity + 452;
  auto t_of = [](std::size_t i) { return static_cast<TimeNs>(i) * 5'000'000 + 777; };
  for (std::size_t i = 0; i < n; ++i) r.push(BufferedSample{t_of(i), static_cast<double>(i), true});
  REQUIRE(r.size() == ClassicalRing::kCapacity);
  const std::size_t first = n - ClassicalRing::kCapacity;
  CHECK(r.at(0).t == t_of(first));
  CHECK(r.at(0).accel == static_cast<double>(first));
  CHECK(r.newest().t == t_of(n - 1));
  for (std::size_t i = 0; i < r.size(); ++i) REQUIRE(r.at(i).accel == static_cast<double>(first + i));
  // accel = index: linear in time, so the window value is the centre's index
  const TimeNs t0 = t_of(first + 3) + 1'000'000;
  const WindowPrediction p = r.predict_window(t0, kTwoT, kMaxGap);
  REQUIRE(p.ok);
  CHECK(p.accel == Approx(static_cast<double>(first + 3) + 2e6 / 5e6).epsilon(1e-13));
  CHECK_FALSE(r.predict_window(t_of(first - 5), kTwoT, kMaxGap).ok);  // dropped
  CHECK(r.last_at_or_before(t_of(first + 7) + 1) == 7);
  CHECK(r.last_at_or_before(t_of(first + 7)) == 7);
  CHECK(r.last_at_or_before(t_of(first + 7) - 1) == 6);
  CHECK(r.last_at_or_before(t_of(first) - 1) == -1);
  CHECK(r.last_at_or_before(t_of(n + 10)) == static_cast<std::ptrdiff_t>(ClassicalRing::kCapacity - 1));
  r.clear();
  CHECK(r.size() == 0);
  CHECK(r.last_at_or_before(t_of(n)) == -1);
}

// last_at_or_before bisects: against a backward scan on rings of every fill
// (partial, full, wrapped) with irregular, strictly increasing stamps, for
// queries before, on, between and after the samples.
TEST_CASE("last_at_or_before equals a backward scan", "[window]") {
  Rng rng(415);
  for (const std::size_t pushes : {std::size_t{0}, std::size_t{1}, std::size_t{2}, std::size_t{37},
                                   ClassicalRing::kCapacity - 1, ClassicalRing::kCapacity,
                                   ClassicalRing::kCapacity + 1, 3 * ClassicalRing::kCapacity + 129}) {
    ClassicalRing r;
    TimeNs t = 1'000'000'000;
    for (std::size_t i = 0; i < pushes; ++i) {
      t += rng.integer(1, 9'000'000);
      r.push(BufferedSample{t, 0.0, true});
    }
    auto scan = [&r](TimeNs q) {
      for (std::size_t k = r.size(); k > 0; --k) {
        if (r.at(k - 1).t <= q) return static_cast<std::ptrdiff_t>(k - 1);
      }
      return std::ptrdiff_t{-1};
    };
    const TimeNs lo = r.size() > 0 ? r.at(0).t - 5 : 0;
    const TimeNs hi = r.size() > 0 ? r.newest().t + 5 : 10;
    for (int q = 0; q < 2000; ++q) {
      const TimeNs at = rng.integer(lo, hi);
      REQUIRE(r.last_at_or_before(at) == scan(at));
    }
    for (std::size_t k = 0; k < r.size(); k += 97) {
      REQUIRE(r.last_at_or_before(r.at(k).t) == static_cast<std::ptrdiff_t>(k));
      REQUIRE(r.last_at_or_before(r.at(k).t - 1) == static_cast<std::ptrdiff_t>(k) - 1);
    }
  }
}

TEST_CASE("nearest() picks the nearest sample", "[window]") {
  const std::vector<Pt> s = {{0, 1.0}, {5'000'000, 2.0}, {10'000'000, 3.0}, {15'000'000, 4.0}};
  const ClassicalRing r = ring_of(s);
  struct Q {
    TimeNs t;
    double expect;
  };
  for (const Q q : {Q{6'000'000, 2.0}, Q{8'000'000, 3.0}, Q{2'400'000, 1.0}, Q{2'600'000, 2.0},
                    Q{10'000'000, 3.0}, Q{15'000'000, 4.0}, Q{14'000'000, 4.0}, Q{1, 1.0}}) {
    const WindowPrediction p = r.nearest(q.t, kMaxGap);
    INFO("time " << q.t);
    REQUIRE(p.ok);
    CHECK(p.accel == q.expect);
    CHECK(p.weight_sq_sum == 1.0);
  }
}
