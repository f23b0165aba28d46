// Datasheet terms -> the model's parameters (docs/scenarios.md derives each).
//
// Conventions (IEEE Std 952-1997 / IEEE Std 1293-1998 terms):
//  - A noise density D [m/s^2/sqrt(Hz)] is the square root of the ONE-SIDED
//    power spectral density S1 = D^2 of the white acceleration noise, as
//    accelerometer datasheets quote it. Sampled at rate fs through an
//    anti-aliasing bandwidth of fs/2 (Nyquist), the per-sample variance is
//    S1 * fs / 2, so sigma_sample = D * sqrt(fs / 2).
//  - The velocity random walk N (IEEE 952's random-walk coefficient, the
//    Allan deviation at tau = 1 s times sqrt(1 s)) is the square root of
//    the TWO-SIDED PSD: N^2 = S1 / 2. A sampled white noise of sigma_sample
//    integrates to sigma_v(t) = sigma_sample * sqrt(t / fs), so
//    sigma_sample = N * sqrt(fs); with N in m/s/sqrt(h), N / 60 in m/s/sqrt(s).
//  - Bias instability BI (the flat floor of the Allan deviation plot) with a
//    correlation time tau_c: modelled as the first-order Gauss-Markov bias
//    whose Allan-deviation peak equals BI. The peak of a Gauss-Markov
//    process of sigma s is kGmAllanPeak * s at tau = 1.89 tau_c (the maximum
//    of sqrt((2x - 3 + 4e^-x - e^-2x) / x^2), x = tau / tau_c), so
//    sigma_GM = BI / kGmAllanPeak.
//  - An atom sensor's sensitivity K per sqrt(Hz) is its Allan deviation at
//    tau = 1 s (white noise): sigma(tau) = K / sqrt(tau). With one shot every
//    P seconds, sigma(tau) = sigma_shot / sqrt(tau / P), so
//    sigma_shot = K / sqrt(P) = K * sqrt(shot rate).
// Pure functions: no validation here (the configuration reader checks signs).
#pragma once

namespace qfusion::config::units {

inline constexpr double kStandardGravity = 9.80665;  // m/s^2 per g (CGPM 1901)
inline constexpr double kGmAllanPeak = 0.6173642831;  // max_x of the expression above (x = 1.8926)
inline constexpr double kSecondsPerHour = 3600.0;

double ug_to_m_s2(double ug);                          // micro-g -> m/s^2
double m_s2_to_ug(double a);
double ppm_to_fraction(double ppm);
// Noise density D [m/s^2/sqrt(Hz)] -> sigma per sample at rate_hz.
double white_sigma_from_density(double density_m_s2_per_rthz, double rate_hz);
// Velocity random walk N [m/s/sqrt(h)] -> sigma per sample at rate_hz.
double white_sigma_from_vrw(double vrw_m_s_per_rth, double rate_hz);
// The inverses (for echoing a model value in datasheet units).
double density_from_white_sigma(double sigma, double rate_hz);
double vrw_from_white_sigma(double sigma, double rate_hz);
// Bias instability [m/s^2] (Allan floor) -> Gauss-Markov sigma [m/s^2].
double gm_sigma_from_bias_instability(double bi_m_s2);
// The Allan deviation of a Gauss-Markov process (sigma, tau_c) at tau (for tests and docs).
double gm_allan_deviation(double sigma, double tau_c_s, double tau_s);
// Atom sensitivity K [m/s^2/sqrt(Hz)] -> sigma per shot with one shot every shot_period_s.
double shot_sigma_from_sensitivity(double k_m_s2_per_rthz, double shot_period_s);

}  // namespace qfusion::config::units
