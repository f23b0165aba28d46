// dm:: elementary functions against a higher-precision reference.
//
// The reference is the long double libm (x87 80-bit on x86-64, binary128 on
// aarch64), accurate to far better than a double ulp, so the measured error is
// dm's own; where long double is just double (armhf) it falls back to std::
// double, which is itself within ~0.5 ulp of the correctly rounded value.
// Error in ulp = |dm(x) - ref(x)| / ulp(ref(x)), ulp = spacing of doubles at |ref|.
#include <catch2/catch.hpp>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "qfusion/core/dmath.hpp"
#include "rng.hpp"

namespace dm = qfusion::core::dm;
using qfusion::testsupport::Rng;

namespace {

using LD = long double;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double ulp_of(double r) {
  const double a = std::fabs(r);
  if (a == 0.0) return std::numeric_limits<double>::denorm_min();
  const double up = std::nextafter(a, kInf);
  if (std::isinf(up)) return a - std::nextafter(a, 0.0);
  return up - a;
}

double ulp_error(double got, LD ref) {
  if (std::isnan(got) && std::isnan(ref)) return 0.0;
  if (std::isinf(got) || std::isinf(ref)) return (got == static_cast<double>(ref)) ? 0.0 : kInf;
  const double r = static_cast<double>(ref);
  const LD diff = std::fabs(static_cast<LD>(got) - ref);
  return static_cast<double>(diff / static_cast<LD>(ulp_of(r)));
}

struct ErrStat {
  double max_ulp = 0.0;
  double worst_x = 0.0;
  std::size_t n = 0;
  void add(double x, double e) {
    ++n;
    if (!(e <= max_ulp)) {
      max_ulp = e;
      worst_x = x;
    }
  }
};

template <class F, class R>
void check(ErrStat& st, double x, F f, R ref) {
  st.add(x, ulp_error(f(x), ref(static_cast<LD>(x))));
}

std::vector<double> linspace(double lo, double hi, std::size_t n) {
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = lo + (hi - lo) * static_cast<double>(i) / static_cast<double>(n - 1);
  return v;
}

const double kMaxUlp = 2.0;  // the documented accuracy (dmath.hpp / docs/method.md)

}  // namespace

TEST_CASE("dm::exp within 2 ulp over its whole finite range", "[dmath]") {
  auto f = [](double x) { return dm::exp(x); };
  auto ref = [](LD x) { return std::exp(x); };
  ErrStat st;
  for (double x : linspace(-745.0, 709.78, 200001)) check(st, x, f, ref);
  Rng rng(11);
  for (int i = 0; i < 100000; ++i) check(st, rng.uniform(-745.0, 709.78), f, ref);
  for (int i = 0; i < 20000; ++i) {  // tiny arguments, log-uniform in [1e-300, 1]
    const double x = std::pow(10.0, rng.uniform(-300.0, 0.0)) * (i % 2 ? 1.0 : -1.0);
    check(st, x, f, ref);
  }
  for (int i = 0; i < 20000; ++i) check(st, rng.uniform(-2.0, 2.0), f, ref);
  INFO("max error " << st.max_ulp << " ulp at x = " << st.worst_x << " over " << st.n << " points");
  CHECK(st.max_ulp <= kMaxUlp);
}

TEST_CASE("dm::exp special values", "[dmath]") {
  CHECK(dm::exp(0.0) == 1.0);
  CHECK(dm::exp(-745.2) == 0.0);  // correctly rounded result is 0 below -745.13
  CHECK(dm::exp(-746.0) == 0.0);
  CHECK(dm::exp(-1e4) == 0.0);
  CHECK(dm::exp(-kInf) == 0.0);
  CHECK(std::isinf(dm::exp(709.79)));
  CHECK(dm::exp(709.79) > 0.0);
  CHECK(std::isinf(dm::exp(1e4)));
  CHECK(std::isinf(dm::exp(kInf)));
  CHECK(std::isfinite(dm::exp(709.78)));
  CHECK(dm::exp(709.78) > 1e308);
  CHECK(std::isnan(dm::exp(kNaN)));
  // Subnormal results are still accurate (ulp there is denorm_min).
  CHECK(ulp_error(dm::exp(-740.0), std::exp(static_cast<LD>(-740.0))) <= kMaxUlp);
}

TEST_CASE("dm::log within 2 ulp, including near 1 and subnormals", "[dmath]") {
  auto f = [](double x) { return dm::log(x); };
  auto ref = [](LD x) { return std::log(x); };
  ErrStat st;
  for (double x : linspace(0.5, 2.0, 200001)) check(st, x, f, ref);      // near 1: tiny results
  for (double x : linspace(1e-3, 1e4, 100001)) check(st, x, f, ref);
  Rng rng(12);
  for (int i = 0; i < 100000; ++i) {  // every binade, normal and subnormal
    const int e = static_cast<int>(rng.integer(-1074, 1023));
    check(st, std::ldexp(rng.uniform(1.0, 2.0), e), f, ref);
  }
  for (int i = 1; i <= 60; ++i) {  // 1 +- 2^-i
    check(st, 1.0 + std::ldexp(1.0, -i), f, ref);
    check(st, 1.0 - std::ldexp(1.0, -i - 1), f, ref);
  }
  check(st, std::numeric_limits<double>::denorm_min(), f, ref);
  check(st, DBL_MIN, f, ref);
  check(st, DBL_MAX, f, ref);
  INFO("max error " << st.max_ulp << " ulp at x = " << st.worst_x << " over " << st.n << " points");
  CHECK(st.max_ulp <= kMaxUlp);
}

TEST_CASE("dm::log special values", "[dmath]") {
  CHECK(dm::log(1.0) == 0.0);
  CHECK(std::isinf(dm::log(0.0)));
  CHECK(dm::log(0.0) < 0.0);
  CHECK(std::isinf(dm::log(-0.0)));
  CHECK(dm::log(-0.0) < 0.0);
  CHECK(std::isnan(dm::log(-1.0)));
  CHECK(std::isnan(dm::log(-1e-300)));
  CHECK(std::isnan(dm::log(kNaN)));
}

TEST_CASE("dm::sin and dm::cos within 2 ulp for |x| <= 4e4", "[dmath]") {
  // 4e4 rad covers the phase range k_eff T^2 * 2000 m/s^2 (16.11 * 2000 + phi0).
  auto fs = [](double x) { return dm::sin(x); };
  auto rs = [](LD x) { return std::sin(x); };
  auto fc = [](double x) { return dm::cos(x); };
  auto rc = [](LD x) { return std::cos(x); };
  ErrStat ss, sc;
  for (double x : linspace(-4e4, 4e4, 400001)) {
    check(ss, x, fs, rs);
    check(sc, x, fc, rc);
  }
  for (double x : linspace(-10.0, 10.0, 100001)) {
    check(ss, x, fs, rs);
    check(sc, x, fc, rc);
  }
  Rng rng(13);
  for (int i = 0; i < 200000; ++i) {
    const double x = rng.uniform(-4e4, 4e4);
    check(ss, x, fs, rs);
    check(sc, x, fc, rc);
  }
  for (int i = 0; i < 20000; ++i) {  // tiny arguments
    const double x = std::pow(10.0, rng.uniform(-300.0, -1.0)) * (i % 2 ? 1.0 : -1.0);
    check(ss, x, fs, rs);
    check(sc, x, fc, rc);
  }
  INFO("sin: max " << ss.max_ulp << " ulp at " << ss.worst_x << "; cos: max " << sc.max_ulp
                   << " ulp at " << sc.worst_x);
  CHECK(ss.max_ulp <= kMaxUlp);
  CHECK(sc.max_ulp <= kMaxUlp);
}

TEST_CASE("dm::sin and dm::cos near multiples of pi/2 up to 4e4 (range reduction)", "[dmath]") {
  // The doubles nearest to k pi/2 give results of order 1e-12..1e-17 for sin
  // (or cos), so a 2-ulp bound there needs the reduction by pi/2 to be
  // accurate far beyond double precision.
  auto fs = [](double x) { return dm::sin(x); };
  auto rs = [](LD x) { return std::sin(x); };
  auto fc = [](double x) { return dm::cos(x); };
  auto rc = [](LD x) { return std::cos(x); };
  ErrStat ss, sc;
  const LD half_pi = 1.570796326794896619231321691639751442L;
  for (int k = -25500; k <= 25500; ++k) {
    const double x = static_cast<double>(static_cast<LD>(k) * half_pi);
    for (double y : {x, std::nextafter(x, kInf), std::nextafter(x, -kInf)}) {
      check(ss, y, fs, rs);
      check(sc, y, fc, rc);
    }
  }
  INFO("sin: max " << ss.max_ulp << " ulp at " << ss.worst_x << "; cos: max " << sc.max_ulp
                   << " ulp at " << sc.worst_x);
  CHECK(ss.max_ulp <= kMaxUlp);
  CHECK(sc.max_ulp <= kMaxUlp);
}

TEST_CASE("dm::sin and dm::cos special values", "[dmath]") {
  CHECK(dm::sin(0.0) == 0.0);
  CHECK(dm::cos(0.0) == 1.0);
  CHECK(std::isnan(dm::sin(kNaN)));
  CHECK(std::isnan(dm::cos(kNaN)));
  CHECK(std::isnan(dm::sin(kInf)));
  CHECK(std::isnan(dm::cos(-kInf)));
  CHECK(std::fabs(dm::sin(1e-300) - 1e-300) == 0.0);
}

TEST_CASE("dm::asin within 2 ulp on [-1, 1]", "[dmath]") {
  auto f = [](double x) { return dm::asin(x); };
  auto ref = [](LD x) { return std::asin(x); };
  ErrStat st;
  for (double x : linspace(-1.0, 1.0, 200001)) check(st, x, f, ref);
  Rng rng(14);
  for (int i = 0; i < 100000; ++i) check(st, rng.uniform(-1.0, 1.0), f, ref);
  for (int i = 1; i <= 52; ++i) {  // approaching the fringe peaks
    check(st, 1.0 - std::ldexp(1.0, -i), f, ref);
    check(st, -1.0 + std::ldexp(1.0, -i), f, ref);
  }
  for (int i = 0; i < 20000; ++i) {
    const double x = std::pow(10.0, rng.uniform(-300.0, -3.0)) * (i % 2 ? 1.0 : -1.0);
    check(st, x, f, ref);
  }
  INFO("max error " << st.max_ulp << " ulp at x = " << st.worst_x << " over " << st.n << " points");
  CHECK(st.max_ulp <= kMaxUlp);
}

TEST_CASE("dm::asin special values", "[dmath]") {
  CHECK(ulp_error(dm::asin(1.0), std::asin(static_cast<LD>(1.0))) <= 1.0);
  CHECK(ulp_error(dm::asin(-1.0), std::asin(static_cast<LD>(-1.0))) <= 1.0);
  CHECK(dm::asin(-1.0) == -dm::asin(1.0));
  CHECK(dm::asin(0.0) == 0.0);
  CHECK(std::isnan(dm::asin(std::nextafter(1.0, 2.0))));
  CHECK(std::isnan(dm::asin(std::nextafter(-1.0, -2.0))));
  CHECK(std::isnan(dm::asin(2.0)));
  CHECK(std::isnan(dm::asin(-1e300)));
  CHECK(std::isnan(dm::asin(kInf)));
  CHECK(std::isnan(dm::asin(kNaN)));
}

TEST_CASE("dm::sqrt is correctly rounded (equals IEEE std::sqrt)", "[dmath]") {
  Rng rng(15);
  std::size_t mismatches = 0;
  double first_bad = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const int e = static_cast<int>(rng.integer(-1074, 1023));
    const double x = std::ldexp(rng.uniform(1.0, 2.0), e);
    if (dm::sqrt(x) != std::sqrt(x)) {
      if (mismatches++ == 0) first_bad = x;
    }
  }
  for (double x : {0.0, 1.0, 2.0, 4.0, DBL_MIN, DBL_MAX, std::numeric_limits<double>::denorm_min()}) {
    if (dm::sqrt(x) != std::sqrt(x)) {
      if (mismatches++ == 0) first_bad = x;
    }
  }
  INFO("first mismatch at x = " << first_bad);
  CHECK(mismatches == 0);
  CHECK(std::isinf(dm::sqrt(kInf)));
  CHECK(std::isnan(dm::sqrt(-1.0)));
  CHECK(std::isnan(dm::sqrt(kNaN)));
}

TEST_CASE("dm::round_half_away matches C round()", "[dmath]") {
  CHECK(dm::round_half_away(0.5) == 1.0);
  CHECK(dm::round_half_away(-0.5) == -1.0);
  CHECK(dm::round_half_away(1.5) == 2.0);
  CHECK(dm::round_half_away(2.5) == 3.0);
  CHECK(dm::round_half_away(-2.5) == -3.0);
  CHECK(dm::round_half_away(0.49999999999999994) == 0.0);  // floor(x + 0.5) gets this wrong
  CHECK(dm::round_half_away(-0.49999999999999994) == 0.0);
  CHECK(dm::round_half_away(4503599627370495.5) == 4503599627370496.0);  // 2^52 - 0.5
  CHECK(dm::round_half_away(4503599627370497.0) == 4503599627370497.0);  // 2^52 + 1
  CHECK(dm::round_half_away(9007199254740993.0) == 9007199254740993.0);
  CHECK(dm::round_half_away(1e300) == 1e300);
  CHECK(dm::round_half_away(-1e300) == -1e300);
  CHECK(dm::round_half_away(0.0) == 0.0);
  Rng rng(16);
  std::size_t bad = 0;
  double first_bad = 0.0;
  for (int i = 0; i < 200000; ++i) {
    double x;
    if (i % 3 == 0) {
      x = static_cast<double>(rng.integer(-100000, 100000)) * 0.5;  // exact halves
    } else {
      x = std::ldexp(rng.uniform(1.0, 2.0), static_cast<int>(rng.integer(-30, 60))) * (i % 2 ? 1.0 : -1.0);
    }
    if (dm::round_half_away(x) != std::round(x)) {
      if (bad++ == 0) first_bad = x;
    }
  }
  INFO("first mismatch at x = " << first_bad);
  CHECK(bad == 0);
}

TEST_CASE("dm::floor matches std::floor", "[dmath]") {
  CHECK(dm::floor(-0.5) == -1.0);
  CHECK(dm::floor(-1.0) == -1.0);
  CHECK(dm::floor(-1e-300) == -1.0);
  CHECK(dm::floor(0.9999999999999999) == 0.0);
  CHECK(dm::floor(4503599627370495.5) == 4503599627370495.0);
  CHECK(dm::floor(-4503599627370495.5) == -4503599627370496.0);
  CHECK(dm::floor(1e300) == 1e300);
  CHECK(dm::floor(-1e300) == -1e300);
  Rng rng(17);
  std::size_t bad = 0;
  double first_bad = 0.0;
  for (int i = 0; i < 200000; ++i) {
    double x;
    if (i % 3 == 0) {
      x = static_cast<double>(rng.integer(-100000, 100000)) * 0.25;
    } else {
      x = std::ldexp(rng.uniform(1.0, 2.0), static_cast<int>(rng.integer(-30, 60))) * (i % 2 ? 1.0 : -1.0);
    }
    if (dm::floor(x) != std::floor(x)) {
      if (bad++ == 0) first_bad = x;
    }
  }
  INFO("first mismatch at x = " << first_bad);
  CHECK(bad == 0);
}

TEST_CASE("dm::is_finite", "[dmath]") {
  CHECK_FALSE(dm::is_finite(kNaN));
  CHECK_FALSE(dm::is_finite(-kNaN));
  CHECK_FALSE(dm::is_finite(kInf));
  CHECK_FALSE(dm::is_finite(-kInf));
  CHECK(dm::is_finite(0.0));
  CHECK(dm::is_finite(-0.0));
  CHECK(dm::is_finite(DBL_MAX));
  CHECK(dm::is_finite(-DBL_MAX));
  CHECK(dm::is_finite(std::numeric_limits<double>::denorm_min()));
  CHECK(dm::is_finite(1.0));
}
