#include "qfusion/sim/truth.hpp"


#include "qfusion/core/dmath.hpp"
#include "qfusion/sim/contract.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

std::array<double, 3> exp_moments(double beta, double h) {
  std::array<double, 3> I{};
  const double x = beta * h;
  const double e = dm::exp(-x);
  if (x < 1.0) {
    // I_k = h^{k+1} e^{-x} sum_{m>=0} k! x^m / (k+1+m)!  (all terms positive)
    double hk1 = h;
    for (int k = 0; k < 3; ++k) {
      double term = 1.0 / static_cast<double>(k + 1);
      double sum = 0.0;
      for (int m = 0; m < 40; ++m) {
        sum += term;
        term *= x / static_cast<double>(k + 2 + m);
        if (term < 1e-18 * sum) break;
      }
      I[static_cast<std::size_t>(k)] = hk1 * e * sum;
      hk1 *= h;
    }
  } else {
    const double b2 = beta * beta;
    I[0] = (1.0 - e) / beta;
    I[1] = (1.0 - e * (1.0 + x)) / b2;
    I[2] = (2.0 - e * (2.0 + 2.0 * x + x * x)) / (b2 * beta);
  }
  return I;
}

Gm2Step gm2_discretise(double omega, double q, double h) {
  Gm2Step st{};
  const double e = dm::exp(-omega * h);
  const double wh = omega * h;
  st.phi[0][0] = e * (1.0 + wh);
  st.phi[0][1] = e * h;
  st.phi[1][0] = -e * omega * omega * h;
  st.phi[1][1] = e * (1.0 - wh);
  // Qd = q int_0^h e^{-2 w s} [s, 1 - w s]^T [s, 1 - w s] ds
  const auto I = exp_moments(2.0 * omega, h);
  const double q11 = q * I[2];
  const double q12 = q * (I[1] - omega * I[2]);
  double q22 = q * (I[0] - 2.0 * omega * I[1] + omega * omega * I[2]);
  if (q22 < 0.0) q22 = 0.0;
  st.q[0][0] = q11;
  st.q[0][1] = q12;
  st.q[1][0] = q12;
  st.q[1][1] = q22;
  if (q11 > 0.0) {
    st.l11 = dm::sqrt(q11);
    st.l21 = q12 / st.l11;
    const double r = q22 - st.l21 * st.l21;
    st.l22 = r > 0.0 ? dm::sqrt(r) : 0.0;
  } else {
    st.l22 = dm::sqrt(q22);
  }
  return st;
}

// --- GaussMarkovTruth -------------------------------------------------------

GaussMarkovTruth::GaussMarkovTruth(const GaussMarkovTruthConfig& cfg, hal::TimeNs t0, std::uint64_t seed,
                                   hal::TimeNs nominal_step_ns)
    : cfg_(cfg), rng_(seed) {
  omega_ = dm::kTwoPi * cfg.corner_hz;
  q_ = 4.0 * omega_ * omega_ * omega_ * cfg.sigma_a * cfg.sigma_a;
  s_.t = t0;
  // Stationary start: a ~ N(0, sigma^2), j ~ N(0, omega^2 sigma^2), independent.
  s_.a = cfg.sigma_a * rng_.gaussian();
  s_.jerk = omega_ * cfg.sigma_a * rng_.gaussian();
  s_.v = 0.0;
  s_.p = 0.0;
  if (nominal_step_ns > 0) {
    cache_[0].dt = nominal_step_ns;
    cache_[0].step = gm2_discretise(omega_, q_, ns_to_s(nominal_step_ns));
    const Gm2Step& st = cache_[0].step;
    const double h = ns_to_s(nominal_step_ns);
    const double h2 = h * h;
    nom_.dt = nominal_step_ns;
    nom_.p00 = st.phi[0][0];
    nom_.p01 = st.phi[0][1];
    nom_.p10 = st.phi[1][0];
    nom_.p11 = st.phi[1][1];
    nom_.l11 = st.l11;
    nom_.l21 = st.l21;
    nom_.l22 = st.l22;
    nom_.h = h;
    nom_.h_2 = h / 2.0;
    nom_.h2_12 = h2 / 12.0;
    nom_.pa0 = 7.0 * h2 / 20.0;
    nom_.pa1 = 3.0 * h2 / 20.0;
    nom_.pj0 = h2 * h / 20.0;
    nom_.pj1 = -(h2 * h / 30.0);
  }
}

// The nominal step: the same transition as any other, the Hermite rule with
// its coefficients multiplied out (the same rule, rounded differently). One
// function for every caller, so all of them round alike.
inline void GaussMarkovTruth::nominal_step(const NominalStep& n, TruthPoint& st, double z1, double z2) {
  const double a0 = st.a;
  const double j0 = st.jerk;
  const double a1 = n.p00 * a0 + n.p01 * j0 + n.l11 * z1;
  const double j1 = n.p10 * a0 + n.p11 * j0 + n.l21 * z1 + n.l22 * z2;
  st.p += n.h * st.v + (n.pa0 * a0 + n.pa1 * a1) + (n.pj0 * j0 + n.pj1 * j1);
  st.v += n.h_2 * (a0 + a1) + n.h2_12 * (j0 - j1);
  st.a = a1;
  st.jerk = j1;
  st.t += n.dt;
}

inline void GaussMarkovTruth::step_nominal(double z1, double z2) { nominal_step(nom_, s_, z1, z2); }

const Gm2Step& GaussMarkovTruth::step_for(hal::TimeNs dt) {
  for (auto& c : cache_) {
    if (c.dt == dt) return c.step;
  }
  CacheEntry& slot = cache_[cache_next_];
  cache_next_ = cache_next_ + 1 < cache_.size() ? cache_next_ + 1 : 1;
  slot.dt = dt;
  slot.step = gm2_discretise(omega_, q_, ns_to_s(dt));
  return slot.step;
}

// One step of dt > 0 with the deviates z1, z2.
void GaussMarkovTruth::step_with(hal::TimeNs dt, double z1, double z2) {
  if (dt == nom_.dt) {
    step_nominal(z1, z2);
    return;
  }
  const Gm2Step& st = step_for(dt);
  const double a1 = st.phi[0][0] * s_.a + st.phi[0][1] * s_.jerk + st.l11 * z1;
  const double j1 = st.phi[1][0] * s_.a + st.phi[1][1] * s_.jerk + st.l21 * z1 + st.l22 * z2;
  hermite_step(s_, ns_to_s(dt), a1, j1);
  s_.t += dt;
}

void GaussMarkovTruth::refill() {
  // Unused deviates move to the front; the rest is drawn anew, so the
  // deviates are consumed in exactly the order they were drawn.
  const std::size_t rem = zlen_ - zpos_;
  for (std::size_t k = 0; k < rem; ++k) z_[k] = z_[zpos_ + k];
  rng_.gaussians(z_ + rem, kZ - rem);
  zpos_ = 0;
  zlen_ = kZ;
}

const TruthPoint& GaussMarkovTruth::step_to(hal::TimeNs t) {
  const hal::TimeNs dt = t - s_.t;
  if (dt == 0) return s_;
  if (dt < 0) contract_violation("GaussMarkovTruth: time went backwards");
  if (zpos_ + 2 > zlen_) refill();
  const double z1 = z_[zpos_], z2 = z_[zpos_ + 1];
  zpos_ += 2;
  step_with(dt, z1, z2);
  return s_;
}

// The same as step_to over every time: each step with dt > 0 takes the next
// two deviates of the buffer.
void GaussMarkovTruth::advance(std::span<const hal::TimeNs> times, std::span<TruthPoint> out) {
  if (out.size() < times.size()) contract_violation("GaussMarkovTruth: output span too small");
  // The nominal step on local copies (the stores to out[] could otherwise
  // alias the coefficients and force reloads).
  const NominalStep n = nom_;
  TruthPoint st = s_;
  const std::size_t count = times.size();
  std::size_t i = 0;
  while (i < count) {
    // Nominal steps while the drawn deviates last: one test per step.
    std::size_t end = i + (zlen_ - zpos_) / 2;
    if (end > count) end = count;
    const double* z = z_ + zpos_;
    while (i < end && times[i] - st.t == n.dt) {
      nominal_step(n, st, z[0], z[1]);
      z += 2;
      out[i++] = st;
    }
    zpos_ = static_cast<std::size_t>(z - z_);
    if (i == count) break;
    // Anything else: a repeated time, another step, the deviates used up.
    const hal::TimeNs dt = times[i] - st.t;
    if (dt != 0) {
      if (dt < 0) {
        s_ = st;
        contract_violation("GaussMarkovTruth: time went backwards");
      }
      if (zpos_ + 2 > zlen_) refill();
      const double z1 = z_[zpos_], z2 = z_[zpos_ + 1];
      zpos_ += 2;
      if (dt == n.dt) {
        nominal_step(n, st, z1, z2);
      } else {
        s_ = st;
        step_with(dt, z1, z2);
        st = s_;
      }
    }
    out[i++] = st;
  }
  s_ = st;
  if (sensed_) {
    for (std::size_t k = 0; k < count; ++k) out[k].a_sensed = out[k].a - delay_s_ * out[k].jerk;
  }
}

// --- SineTruth ---------------------------------------------------------------

SineTruth::SineTruth(const SineTruthConfig& cfg, hal::TimeNs t0) : cfg_(cfg), t0_(t0) {
  const TruthPoint e = exact(t0);
  s_ = e;
}

TruthPoint SineTruth::exact(hal::TimeNs t) const {
  const double w = dm::kTwoPi * cfg_.frequency_hz;
  const double tau = ns_to_s(t - t0_);
  const double ph = w * tau + cfg_.phase_rad;
  const double A = cfg_.amplitude;
  const double c = cfg_.offset;
  TruthPoint e{};
  e.t = t;
  e.a = c + A * dm::sin(ph);
  e.jerk = A * w * dm::cos(ph);
  e.v = c * tau + (A / w) * (dm::cos(cfg_.phase_rad) - dm::cos(ph));
  e.p = 0.5 * c * tau * tau + (A / w) * dm::cos(cfg_.phase_rad) * tau -
        (A / (w * w)) * (dm::sin(ph) - dm::sin(cfg_.phase_rad));
  return e;
}

void SineTruth::advance(std::span<const hal::TimeNs> times, std::span<TruthPoint> out) {
  if (out.size() < times.size()) contract_violation("SineTruth: output span too small");
  const double w = dm::kTwoPi * cfg_.frequency_hz;
  for (std::size_t i = 0; i < times.size(); ++i) {
    const hal::TimeNs t = times[i];
    const hal::TimeNs dt = t - s_.t;
    if (dt < 0) contract_violation("SineTruth: time went backwards");
    if (dt > 0) {
      const double ph = w * ns_to_s(t - t0_) + cfg_.phase_rad;
      const double a1 = cfg_.offset + cfg_.amplitude * dm::sin(ph);
      const double j1 = cfg_.amplitude * w * dm::cos(ph);
      hermite_step(s_, ns_to_s(dt), a1, j1);
      s_.t = t;
    }
    out[i] = s_;
    if (sensed_) {
      const double ph = w * ns_to_s(t - t0_) + cfg_.phase_rad;
      out[i].a_sensed = cfg_.offset + cfg_.amplitude * (gain_.re * dm::sin(ph) + gain_.im * dm::cos(ph));
    }
  }
}

// --- Window quadrature -------------------------------------------------------

WindowQuadrature::WindowQuadrature(hal::TimeNs two_T_ns, int substeps) : two_T_ns_(two_T_ns), m_(substeps) {
  if (substeps < 4 || substeps > kMaxSubsteps || substeps % 4 != 0 || two_T_ns <= 0) {
    contract_violation("WindowQuadrature: substeps must be a multiple of 4 in [4, 64]");
  }
  // Weights c_j g(tau_j) (h/3) / T^2 with tau_j = j h, h = 2T/M. In units of
  // T, tau_j = 2j/M and h = 2/M, so the weight is c_j g_j (2/M) / 3.
  const double hm = 2.0 / static_cast<double>(m_);
  for (int j = 0; j <= m_; ++j) {
    const double tau = hm * static_cast<double>(j);
    const double g = tau <= 1.0 ? tau : 2.0 - tau;
    const double c = (j == 0 || j == m_) ? 1.0 : (j % 2 == 1 ? 4.0 : 2.0);
    w_[static_cast<std::size_t>(j)] = c * g * hm / 3.0;
  }
}

double window_average(TruthProfile& truth, const WindowQuadrature& quad, hal::TimeNs t0) {
  double acc = 0.0;
  for (int j = 0; j < quad.nodes(); ++j) acc += quad.weight(j) * truth.advance_to(t0 + quad.node_offset(j)).a;
  return acc;
}

}  // namespace qfusion::sim
