#include "qfusion/sim/allan.hpp"

#include <algorithm>
#include <cmath>

namespace qfusion::sim {

const char* to_string(AllanNoise n) {
  switch (n) {
    case AllanNoise::WhitePM: return "white-pm";
    case AllanNoise::FlickerPM: return "flicker-pm";
    case AllanNoise::WhiteFM: return "white-fm";
    case AllanNoise::FlickerFM: return "flicker-fm";
    case AllanNoise::RandomWalkFM: return "random-walk-fm";
  }
  return "?";
}

double allan_edf(AllanNoise noise, std::uint64_t n_rate, std::uint64_t m_in) {
  const double nx = static_cast<double>(n_rate) + 1.0;  // phase points
  const double m = static_cast<double>(m_in);
  double edf = 1.0;
  switch (noise) {
    case AllanNoise::WhitePM:
      edf = (nx + 1.0) * (nx - 2.0 * m) / (2.0 * (nx - m));
      break;
    case AllanNoise::FlickerPM: {
      const double l1 = std::log((nx - 1.0) / (2.0 * m));
      const double l2 = std::log((2.0 * m + 1.0) * (nx - 1.0) / 4.0);
      edf = l1 > 0.0 && l2 > 0.0 ? std::exp(std::sqrt(l1 * l2)) : 1.0;
      break;
    }
    case AllanNoise::WhiteFM:
      edf = (3.0 * (nx - 1.0) / (2.0 * m) - 2.0 * (nx - 2.0) / nx) * 4.0 * m * m / (4.0 * m * m + 5.0);
      break;
    case AllanNoise::FlickerFM:
      edf = m_in == 1 ? 2.0 * (nx - 2.0) / (2.3 * nx - 4.9) : 5.0 * nx * nx / (4.0 * m * (nx + 3.0 * m));
      break;
    case AllanNoise::RandomWalkFM: {
      const double a = nx - 1.0;
      edf = (nx - 2.0) / m * (a * a - 3.0 * m * a + 4.0 * m * m) / ((nx - 3.0) * (nx - 3.0));
      break;
    }
  }
  if (!(edf >= 1.0)) edf = 1.0;  // also NaN
  return edf;
}

double chi2_quantile(double nu, double z) {
  const double c = 2.0 / (9.0 * nu);
  double b = 1.0 - c + z * std::sqrt(c);
  if (b < 1e-3) b = 1e-3;  // the approximation's far lower tail for tiny nu
  return nu * b * b * b;
}

AllanAccumulator::AllanAccumulator(double tau0_s, std::size_t capacity) : tau0_(tau0_s) {
  x_.reserve(capacity + 1);
  x_.push_back(0.0);
}

double AllanAccumulator::mean() const {
  if (n_ == 0) return 0.0;
  return ref_ + x_.back() / static_cast<double>(n_);
}

double AllanAccumulator::avar(std::uint64_t m) const {
  if (m == 0 || n_ < 2 * m + 1) return 0.0;
  const std::size_t terms = static_cast<std::size_t>(n_ - 2 * m + 1);  // <= x_.size()
  const double* x = x_.data();
  // Four partial sums: independent chains the CPU can overlap.
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  std::size_t j = 0;
  for (; j + 4 <= terms; j += 4) {
    const double d0 = x[j + 2 * m] - 2.0 * x[j + m] + x[j];
    const double d1 = x[j + 1 + 2 * m] - 2.0 * x[j + 1 + m] + x[j + 1];
    const double d2 = x[j + 2 + 2 * m] - 2.0 * x[j + 2 + m] + x[j + 2];
    const double d3 = x[j + 3 + 2 * m] - 2.0 * x[j + 3 + m] + x[j + 3];
    s0 += d0 * d0;
    s1 += d1 * d1;
    s2 += d2 * d2;
    s3 += d3 * d3;
  }
  for (; j < terms; ++j) {
    const double d = x[j + 2 * m] - 2.0 * x[j + m] + x[j];
    s0 += d * d;
  }
  const double md = static_cast<double>(m);
  return (s0 + s1 + s2 + s3) / (2.0 * md * md * static_cast<double>(terms));
}

std::vector<std::uint64_t> AllanAccumulator::octaves(std::uint64_t min_terms) const {
  std::vector<std::uint64_t> ms;
  if (min_terms < 1) min_terms = 1;
  for (std::uint64_t m = 1; n_ + 1 >= 2 * m + min_terms; m *= 2) ms.push_back(m);
  return ms;
}

namespace {

AllanNoise noise_for_slope(double slope) {
  if (slope < -0.75) return AllanNoise::WhitePM;
  if (slope < -0.25) return AllanNoise::WhiteFM;
  if (slope < 0.25) return AllanNoise::FlickerFM;
  return AllanNoise::RandomWalkFM;
}

// Local log-log slope at i: centred where possible.
template <typename Get>
double local_slope(std::size_t n, std::size_t i, Get get) {
  if (n < 2) return 0.0;
  const std::size_t a = i == 0 ? 0 : i - 1;
  const std::size_t b = i + 1 < n ? i + 1 : n - 1;
  if (a == b) return 0.0;
  double ta = 0.0, sa = 0.0, tb = 0.0, sb = 0.0;
  get(a, ta, sa);
  get(b, tb, sb);
  if (!(sa > 0.0) || !(sb > 0.0)) return 0.0;
  return std::log(sb / sa) / std::log(tb / ta);
}

}  // namespace

std::vector<AllanPoint> AllanAccumulator::evaluate(std::span<const std::uint64_t> ms, AllanNoise noise,
                                                   bool auto_noise) const {
  std::vector<AllanPoint> pts;
  for (std::uint64_t m : ms) {
    if (m == 0 || n_ < 2 * m + 1) continue;
    AllanPoint p{};
    p.m = m;
    p.tau = static_cast<double>(m) * tau0_;
    p.avar = avar(m);
    p.adev = std::sqrt(p.avar);
    p.terms = n_ - 2 * m + 1;
    pts.push_back(p);
  }
  for (std::size_t i = 0; i < pts.size(); ++i) {
    AllanPoint& p = pts[i];
    p.noise = noise;
    if (auto_noise) {
      p.noise = noise_for_slope(local_slope(pts.size(), i, [&](std::size_t k, double& t, double& s) {
        t = pts[k].tau;
        s = pts[k].adev;
      }));
      if (p.noise == AllanNoise::WhitePM) p.noise = AllanNoise::WhiteFM;  // no PM noise in a rate signal
    }
    p.edf = allan_edf(p.noise, n_, p.m);
    // 1-sigma (68.27 %) two-sided: z = -+1.
    p.adev_lo = std::sqrt(p.avar * p.edf / chi2_quantile(p.edf, 1.0));
    p.adev_hi = std::sqrt(p.avar * p.edf / chi2_quantile(p.edf, -1.0));
  }
  return pts;
}

double allan_variance_direct(std::span<const double> y, std::uint64_t m) {
  const std::size_t n = y.size();
  if (m == 0 || n < 2 * m + 1) return 0.0;
  double s = 0.0;
  const std::size_t mm = static_cast<std::size_t>(m);  // 2m + 1 <= n: fits size_t
  const std::size_t terms = n - 2 * mm + 1;
  for (std::size_t j = 0; j < terms; ++j) {
    double a = 0.0, b = 0.0;
    for (std::size_t i = 0; i < mm; ++i) {
      a += y[j + i];
      b += y[j + mm + i];
    }
    const double d = (b - a) / static_cast<double>(m);
    s += d * d;
  }
  return s / (2.0 * static_cast<double>(terms));
}

double allan_variance_white(double sigma, std::uint64_t m) {
  return m == 0 ? 0.0 : sigma * sigma / static_cast<double>(m);
}

double allan_variance_gauss_markov(double sigma, double tau0_s, double tc_s, std::uint64_t m_in) {
  if (m_in == 0) return 0.0;
  const double m = static_cast<double>(m_in);
  const double x = tau0_s / tc_s;
  const double rho = std::exp(-x);
  const double one_m_rho = -std::expm1(-x);      // 1 - rho without cancellation
  const double one_m_rhom = -std::expm1(-m * x);  // 1 - rho^m
  const double num = 2.0 * rho * (m * one_m_rho - one_m_rhom) - rho * one_m_rhom * one_m_rhom;
  return sigma * sigma / (m * m) * (m + num / (one_m_rho * one_m_rho));
}

double allan_variance_gauss_markov_continuous(double sigma, double tc_s, double tau_s) {
  const double u = tau_s / tc_s;
  return sigma * sigma / (u * u) * (2.0 * u - 3.0 + 4.0 * std::exp(-u) - std::exp(-2.0 * u));
}

AllanReadout allan_readout(std::span<const AllanPoint> c) {
  AllanReadout r{};
  const std::size_t n = c.size();
  if (n == 0) return r;
  std::vector<double> slope(n);
  for (std::size_t i = 0; i < n; ++i) {
    slope[i] = local_slope(n, i, [&](std::size_t k, double& t, double& s) {
      t = c[k].tau;
      s = c[k].adev;
    });
  }

  // White (-1/2) runs: the first (local slope within 0.1 of -1/2, at least
  // 2 points) gives the velocity random walk; the last one after it that is
  // separated from it by a point off the line (tolerance 0.2: the long-tau
  // points have few degrees of freedom) the long-tau white level.
  struct Run {
    std::size_t i, j;
    double level;
  };
  auto find_runs = [&](std::size_t from, double tol) {
    std::vector<Run> runs;
    for (std::size_t i = from; i < n; ++i) {
      if (std::fabs(slope[i] + 0.5) > tol) continue;
      std::size_t j = i;
      while (j + 1 < n && std::fabs(slope[j + 1] + 0.5) <= tol) ++j;
      if (j > i) {
        double acc = 0.0;
        for (std::size_t k = i; k <= j; ++k) acc += std::log(c[k].adev) + 0.5 * std::log(c[k].tau);
        runs.push_back(Run{i, j, std::exp(acc / static_cast<double>(j - i + 1))});
      }
      i = j;
    }
    return runs;
  };
  const std::vector<Run> first = find_runs(0, 0.1);
  if (!first.empty()) {
    const Run& f = first.front();
    r.white_found = true;
    r.vrw = f.level;
    r.white_tau_lo = c[f.i].tau;
    r.white_tau_hi = c[f.j].tau;
    const std::vector<Run> later = find_runs(f.j + 2, 0.2);
    if (!later.empty()) {
      const Run& l = later.back();
      r.long_white_found = true;
      r.vrw_long = l.level;
      r.long_white_tau_lo = c[l.i].tau;
      r.long_white_tau_hi = c[l.j].tau;
    }
  }

  // Bias instability: the minimum.
  std::size_t imin = 0;
  for (std::size_t i = 1; i < n; ++i) {
    if (c[i].adev < c[imin].adev) imin = i;
  }
  r.adev_min = c[imin].adev;
  r.tau_min = c[imin].tau;
  r.bias_instability = r.adev_min / kFlickerFloorFactor;
  r.floor_found = imin + 1 < n;

  // Rate random walk: after the minimum, the +1/2 slope points.
  double acc = 0.0;
  std::size_t cnt = 0;
  for (std::size_t i = imin + 1; i < n; ++i) {
    if (std::fabs(slope[i] - 0.5) > 0.15) {
      if (cnt > 0) break;
      continue;
    }
    if (cnt == 0) r.rrw_tau_lo = c[i].tau;
    r.rrw_tau_hi = c[i].tau;
    acc += std::log(c[i].adev) - 0.5 * std::log(c[i].tau / 3.0);
    ++cnt;
  }
  if (cnt >= 2) {
    r.rrw_found = true;
    r.rrw = std::exp(acc / static_cast<double>(cnt));
  }
  return r;
}

}  // namespace qfusion::sim
