#include "qfusion/sim/binomial.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

namespace {

// ln(k!) for k = 0..15, correctly rounded.
constexpr double kLogFactTable[16] = {
    0.0,
    0.0,
    0.69314718055994529,
    1.791759469228055,
    3.1780538303479458,
    4.7874917427820458,
    6.5792512120101012,
    8.5251613610654147,
    10.604602902745251,
    12.801827480081469,
    15.104412573075516,
    17.502307845873887,
    19.987214495661885,
    22.552163853123425,
    25.19122118273868,
    27.89927138384089,
};

constexpr double kHalfLogTwoPi = 0.91893853320467278;

}  // namespace

double log_factorial(std::uint64_t k) {
  if (k < 16) return kLogFactTable[k];
  const double x = static_cast<double>(k);
  const double ix = 1.0 / x;
  const double ix2 = ix * ix;
  // 1/(12x) - 1/(360x^3) + 1/(1260x^5) - 1/(1680x^7)
  const double series = ix * (1.0 / 12.0 - ix2 * (1.0 / 360.0 - ix2 * (1.0 / 1260.0 - ix2 * (1.0 / 1680.0))));
  return (x + 0.5) * dm::log(x) - x + kHalfLogTwoPi + series;
}

std::uint64_t binomial_inversion(Xoshiro256pp& rng, std::uint64_t n, double p) {
  // Sequential search: P(0) = q^n, P(k) = P(k-1) * ((n + 1)/k - 1) * p/q.
  const double q = 1.0 - p;
  const double s = p / q;
  const double a = (static_cast<double>(n) + 1.0) * s;
  const double r0 = dm::exp(static_cast<double>(n) * dm::log(q));
  for (;;) {
    double u = rng.uniform();
    double r = r0;
    std::uint64_t k = 0;
    for (;;) {
      if (u < r) return k;
      u -= r;
      ++k;
      if (k > n) break;  // rounding left some mass past n: draw again
      r *= a / static_cast<double>(k) - s;
    }
  }
}

std::uint64_t binomial_btrs(Xoshiro256pp& rng, std::uint64_t n, double p) {
  const double nd = static_cast<double>(n);
  const double q = 1.0 - p;
  const double spq = dm::sqrt(nd * p * q);
  const double b = 1.15 + 2.53 * spq;
  const double a = -0.0873 + 0.0248 * b + 0.01 * p;
  const double c = nd * p + 0.5;
  const double v_r = 0.92 - 4.2 / b;
  const double alpha = (2.83 + 5.1 / b) * spq;
  const double lpq = dm::log(p / q);
  const double m_d = dm::floor((nd + 1.0) * p);
  const auto m = static_cast<std::uint64_t>(m_d);
  const double h = log_factorial(m) + log_factorial(n - m);
  for (;;) {
    const double u = rng.uniform() - 0.5;
    double v = rng.uniform();
    const double us = 0.5 - (u < 0.0 ? -u : u);
    if (us <= 0.0) continue;
    const double kd = dm::floor((2.0 * a / us + b) * u + c);
    if (kd < 0.0 || kd > nd) continue;
    const auto k = static_cast<std::uint64_t>(kd);
    if (us >= 0.07 && v <= v_r) return k;  // squeeze: inside the hat for sure
    v = dm::log(v * alpha / (a / (us * us) + b));
    if (v <= h - log_factorial(k) - log_factorial(n - k) + (kd - m_d) * lpq) return k;
  }
}

std::uint64_t binomial(Xoshiro256pp& rng, std::uint64_t n, double p) {
  if (!(p > 0.0) || n == 0) return 0;  // also NaN
  if (p >= 1.0) return n;
  if (p > 0.5) return n - binomial(rng, n, 1.0 - p);
  if (static_cast<double>(n) * p < kBtrsMinMean) return binomial_inversion(rng, n, p);
  return binomial_btrs(rng, n, p);
}

}  // namespace qfusion::sim
