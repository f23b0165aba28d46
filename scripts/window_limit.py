#!/usr/bin/python3
"""The limit of the classical window prediction in the figs6-8 scenario
(docs/method.md, "The limit of the window prediction").

The atoms measure Y = (1/T^2) int_0^2T g(tau) a(t0 + tau) dtau (triangular g);
the classical sensor gives x_k = a(k h) + n_k, n_k white with sigma_c per
sample. Truth: the critically damped Gauss-Markov a(t) of sim/truth.hpp,
autocovariance R(tau) = sigma_a^2 (1 + w_c|tau|) e^{-w_c|tau|}, two-sided
PSD S_a(f) = 4 w_c^3 sigma_a^2 / ((2 pi f)^2 + w_c^2)^2 per Hz (integral over
f = sigma_a^2). The constant and Gauss-Markov bias of the sensor is constant
over the few hundred ms that matter and is the filter's job: left out.

Computes, for 200 Hz, 1 kHz and 4 kHz (sigma_c x sqrt(rate/200), no
anti-aliasing filter: what `qfusion-sim --classical-rate` simulates):
  1. the non-causal Wiener limit from the infinite two-sided sample record,
     with the aliasing of the sampled truth, as a function of the window's
     phase phi between samples, plus the forms without aliasing;
  2. the same from the N nearest samples (finite Gaussian conditioning with
     the exact covariance), against N;
  3. the causal limit with a lookahead L past the window's end (L = the
     readout latency, 0, and the window's start);
  4. today's estimators: linear (and at h <= T cubic) interpolation
     integrated against g;
  5. the shot residual sqrt(sigma_q^2 + MSE) and the fused velocity RMS at
     1000 s scaled from the measured 0.0545 m/s at 1.372e-3.
numpy only, deterministic. Usage: window_limit.py [--json FILE] [--quick]
"""
import argparse
import json
import math
import sys

import numpy as np

# The scenario (sim/truth.hpp, sim/classical_sensor.hpp, core/config.hpp,
# sim/atom_sensor.hpp defaults).
SIGMA_A = 1.0            # m/s^2, GaussMarkovTruthConfig::sigma_a
CORNER_HZ = 0.1          # GaussMarkovTruthConfig::corner_hz
HALF_T = 1e-3            # s, AtomConfig::half_interrogation_s
SIGMA_C_200 = 1.4e-3     # m/s^2 per sample at 200 Hz, ClassicalConfig::white_sigma
RATE_REF = 200.0         # Hz, ClassicalConfig::rate_hz
TRIGGER_OFFSET = 1.3e-3  # s, AtomSensorConfig::trigger_offset_s (1 s shot period: fixed phase)
LATENCY = 20e-3          # s, AtomSensorConfig::readout_latency_s
WAVELENGTH = 780e-9      # m
ATOMS = 1e4
SIGMA_Q = WAVELENGTH / (4.0 * math.pi * HALF_T ** 2 * math.sqrt(ATOMS))  # 1/(k_eff T^2 sqrt N)
V_RMS_REF = 0.0545       # m/s, figs6-8 qfusion fused velocity RMS at 1000 s (docs/RESULTS.md)
RESIDUAL_REF = 1.372e-3  # m/s/sqrt(s), its fused long-tau white level (Allan)
RATES = (200.0, 1000.0, 4000.0)


class Model:
    def __init__(self, rate_hz, sigma_a=SIGMA_A, corner_hz=CORNER_HZ, half_t=HALF_T, sigma_c_ref=SIGMA_C_200):
        self.fs = float(rate_hz)
        self.h = 1.0 / self.fs
        self.sigma_a = sigma_a
        self.omega = 2.0 * math.pi * corner_hz
        self.T = half_t
        self.sigma_c = sigma_c_ref * math.sqrt(self.fs / RATE_REF)  # constant noise density
        self.Sn = self.sigma_c ** 2 / self.fs                       # two-sided, per Hz, |f| < fs/2
        self._var_y = None

    # --- frequency domain -----------------------------------------------
    def psd(self, f):
        w = 2.0 * np.pi * f
        return 4.0 * self.omega ** 3 * self.sigma_a ** 2 / (w * w + self.omega ** 2) ** 2

    def gain(self, f):
        # (1/T^2) g = box(T) * box(T) / T^2: H(f) = sinc^2(fT) e^{i 2 pi f T}.
        return np.sinc(f * self.T) ** 2

    def centre_phase(self, t0):
        """Window centre t0 + T in sample periods past the last sample, in [0, 1)."""
        x = (t0 + self.T) / self.h
        return x - math.floor(x)

    # --- time domain ----------------------------------------------------
    def cov(self, tau):
        x = self.omega * np.abs(tau)
        return self.sigma_a ** 2 * (1.0 + x) * np.exp(-x)

    def g(self, tau):
        return np.where(tau <= self.T, tau, 2.0 * self.T - tau) / self.T ** 2


GL_X, GL_W = np.polynomial.legendre.leggauss(24)


def gl_panels(edges):
    """Nodes and weights of 24-point Gauss-Legendre on each panel of edges."""
    a = np.asarray(edges[:-1])[:, None]
    b = np.asarray(edges[1:])[:, None]
    x = 0.5 * (a + b) + 0.5 * (b - a) * GL_X[None, :]
    w = 0.5 * (b - a) * GL_W[None, :]
    return x.ravel(), w.ravel()


# ---------------------------------------------------------------------------
# 1. Frequency domain.
#
# The record x_k has the folded spectrum S_x(f) = sum_m S_a(f + m fs) + S_n on
# |f| < fs/2 (its covariance is int_band S_x e^{i 2 pi f k h} df), and
# Cov(Y, x_k) = int_band S_Yx e^{-i 2 pi f k h} df with
# S_Yx = sum_m S_m H_m e^{i 2 pi f_m tc}, f_m = f + m fs, tc the window centre.
# The best linear estimate from the whole record leaves
#   MSE = Var Y - int_band |S_Yx|^2 / S_x df
#       = int_band [S_n Q + (P Q - |C|^2)] / (P + S_n) df,
# P = sum_m S_m, Q = sum_m |H_m|^2 S_m (so Var Y = int_band Q),
# C = sum_m S_m |H_m| e^{i 2 pi m phi}, phi = tc/h mod 1. P Q - |C|^2 =
# (1/2) sum_{m,n} S_m S_n |H_m e_m - H_n e_n|^2 >= 0 is the aliasing term;
# without aliasing (m = 0 only in P and C) it is sum_{m != 0} |H_m|^2 S_m P,
# i.e. the band's part plus all of the truth outside it.
# The integrand has no peak at f = 0 (it tends to S_n |H|^2), so a log grid
# integrates it to ~1e-12 (checked by doubling the panels: precision()).
# ---------------------------------------------------------------------------
def freq_grid(m, panels=48):
    edges = np.concatenate([[0.0], np.geomspace(1e-3, m.fs / 2.0, panels)])
    return gl_panels(edges)


def wiener_sampled(m, phi, alias_m=40, panels=48):
    """Non-causal Wiener MSE from the infinite sample record at centre phase phi.
    Returns dict(total, alias) [m^2/s^4]."""
    f, wq = freq_grid(m, panels)
    k = np.arange(-alias_m, alias_m + 1)
    fm = f[:, None] + k[None, :] * m.fs
    S = m.psd(fm)
    s = m.gain(fm)
    P = S.sum(axis=1)
    Q = (s * s * S).sum(axis=1)
    C = (S * s * np.exp(2j * np.pi * k * phi)[None, :]).sum(axis=1)
    lag = np.maximum(P * Q - np.abs(C) ** 2, 0.0)
    noise = m.Sn * Q / (P + m.Sn)
    alias = lag / (P + m.Sn)
    # Even integrand: twice the half band.
    return dict(total=2.0 * float(np.sum(wq * (noise + alias))), alias=2.0 * float(np.sum(wq * alias)))


def wiener_no_alias(m, panels=48):
    """Band-limited form without aliasing: int_band |H|^2 S S_n/(S + S_n) + int_out |H|^2 S."""
    f, wq = freq_grid(m, panels)
    S = m.psd(f)
    s2 = m.gain(f) ** 2
    inband = 2.0 * float(np.sum(wq * s2 * S * m.Sn / (S + m.Sn)))
    # Outside the band: |f| in [fs/2, inf), mapped onto panels in f up to 1e3 fs plus the A/f^4 tail.
    edges = np.geomspace(m.fs / 2.0, 1e3 * m.fs, 200)
    fo, wo = gl_panels(edges)
    out = 2.0 * float(np.sum(wo * m.gain(fo) ** 2 * m.psd(fo)))
    return inband + out


def wiener_continuous(m, panels=48):
    """The continuous form: int over all f of |H|^2 S S_n / (S + S_n) (S_n on all f)."""
    edges = np.concatenate([[0.0], np.geomspace(1e-3, 1e3 * m.fs, panels * 2)])
    f, wq = gl_panels(edges)
    S = m.psd(f)
    return 2.0 * float(np.sum(wq * m.gain(f) ** 2 * S * m.Sn / (S + m.Sn)))


def psd_integral(m):
    """int S_a df over all f (must be sigma_a^2: the convention check)."""
    edges = np.concatenate([[0.0], np.geomspace(1e-4, 1e4, 160)])
    f, w = gl_panels(edges)
    return 2.0 * float(np.sum(w * m.psd(f)))


def wiener_phase_mean(m, n_phase=32):
    """Mean over a uniform window phase (midpoint rule in phi)."""
    phis = (np.arange(n_phase) + 0.5) / n_phase
    return float(np.mean([wiener_sampled(m, p)["total"] for p in phis]))


# ---------------------------------------------------------------------------
# 2./3. Time domain: Y conditioned on a finite set of samples.
# Cov(Y, a(t_k)) = int w(tau) R(t0 + tau - t_k) dtau and Var Y =
# int int w w R, by Gauss-Legendre on panels split where g has its kink (T)
# and R its |tau|^3 term (tau = t_k - t0); both smooth there otherwise.
# MSE = Var Y - c' (K + sigma_c^2 I)^{-1} c, as the last pivot of the
# Cholesky factor of the joint covariance of [x, Y] (backward stable: the
# error is ~ n eps (1 + sum|w|)^2, ~1e-13, against MSE ~ 3e-7).
# ---------------------------------------------------------------------------
def var_y(m):
    if m._var_y is None:
        tau, wt = gl_panels([0.0, m.T, 2.0 * m.T])
        inner = np.empty_like(tau)
        for i, t in enumerate(tau):
            edges = sorted({0.0, m.T, 2.0 * m.T, float(t)})
            x, w = gl_panels(edges)
            inner[i] = np.sum(w * m.g(x) * m.cov(t - x))
        m._var_y = float(np.sum(wt * m.g(tau) * inner))
    return m._var_y


def cross_cov(m, t0, times):
    """Cov(Y, a(t_k)) for the window starting at t0."""
    times = np.asarray(times, dtype=float)
    x, w = gl_panels([0.0, m.T, 2.0 * m.T])
    gw = w * m.g(x)
    out = (gw[None, :] * m.cov(t0 + x[None, :] - times[:, None])).sum(axis=1)
    inside = np.nonzero((times > t0) & (times < t0 + 2.0 * m.T))[0]
    for i in inside:
        edges = sorted({0.0, m.T, 2.0 * m.T, float(times[i] - t0)})
        xi, wi = gl_panels(edges)
        out[i] = np.sum(wi * m.g(xi) * m.cov(t0 + xi - times[i]))
    return out


def sample_cov(m, times):
    times = np.asarray(times, dtype=float)
    return m.cov(times[:, None] - times[None, :]) + m.sigma_c ** 2 * np.eye(len(times))


def mse_given(m, t0, times):
    """MSE of the best linear estimate of Y from the samples at `times`."""
    n = len(times)
    J = np.empty((n + 1, n + 1))
    J[:n, :n] = sample_cov(m, times)
    c = cross_cov(m, t0, times)
    J[:n, n] = c
    J[n, :n] = c
    J[n, n] = var_y(m)
    L = np.linalg.cholesky(J)
    return float(L[n, n] ** 2)


def mse_nested(m, t0, times):
    """MSE given the first j of `times`, for every j = 1..n (one factorisation:
    the innovations z = L^{-1} c, MSE_j = Var Y - sum_{i<=j} z_i^2)."""
    L = np.linalg.cholesky(sample_cov(m, times))
    z = np.linalg.solve(L, cross_cov(m, t0, times))  # L is triangular; n <= a few thousand
    return var_y(m) - np.cumsum(z * z)


def window_start(m, phi):
    """A window start t0 > 0 whose centre is phi sample periods past a sample."""
    return (math.ceil((2.0 * m.T) / m.h) + 2 + phi) * m.h - m.T


def nearest_times(m, t0, n):
    """The n sample instants nearest to the window centre."""
    tc = t0 + m.T
    k0 = math.floor(tc / m.h)
    ks = np.arange(k0 - n, k0 + n + 2)
    order = np.argsort(np.abs(ks * m.h - tc), kind="stable")
    return np.sort(ks[order[:n]] * m.h)


def mse_nearest(m, phi, n):
    t0 = window_start(m, phi)
    return mse_given(m, t0, nearest_times(m, t0, n))


def lookahead_curve(m, phi, past_s=0.4, ahead_s=0.1):
    """MSE given all samples from past_s before the window up to t0 + 2T + L,
    for each L from the window's end on. Returns (L values [s], MSE)."""
    t0 = window_start(m, phi)
    k_lo = math.ceil((t0 - past_s) / m.h)
    k_end = math.floor((t0 + 2.0 * m.T) / m.h + 1e-9)
    k_hi = math.floor((t0 + 2.0 * m.T + ahead_s) / m.h)
    ks = np.arange(k_lo, k_hi + 1)
    mse = mse_nested(m, t0, ks * m.h)
    first = k_end - k_lo  # index of the last sample at or before the window's end
    lag = ks[first:] * m.h - (t0 + 2.0 * m.T)
    before_start = int(math.floor(t0 / m.h + 1e-9) - k_lo)
    return np.maximum(lag, 0.0), mse[first:], float(mse[before_start])


# ---------------------------------------------------------------------------
# 4. Interpolation estimators: Y_hat = sum w_k x_k with w_k = int w(tau)
# l_k(t0 + tau) dtau, l_k the Lagrange basis of the segment at t (linear: its
# two end samples; cubic: t_{j-1} .. t_{j+2}); Gauss-Legendre on each piece
# between samples and T is exact (polynomial integrands).
# MSE = Var Y - 2 w.c + w' R w + sigma_c^2 sum w^2.
# ---------------------------------------------------------------------------
def interp_weights(m, t0, order):
    j_lo = math.floor(t0 / m.h + 1e-12)
    j_hi = math.ceil((t0 + 2.0 * m.T) / m.h - 1e-12)
    ks = np.arange(j_lo - 1, j_hi + 2)
    w = np.zeros(len(ks))
    for j in range(j_lo, j_hi):
        ta, tb = j * m.h, (j + 1) * m.h
        lo, hi = max(ta, t0), min(tb, t0 + 2.0 * m.T)
        if hi <= lo:
            continue
        edges = sorted({lo, hi} | ({t0 + m.T} if lo < t0 + m.T < hi else set()))
        t, wt = gl_panels(edges)
        gw = wt * m.g(t - t0)
        stencil = [j, j + 1] if order == "linear" else [j - 1, j, j + 1, j + 2]
        for s in stencil:
            basis = np.ones_like(t)
            for r in stencil:
                if r != s:
                    basis *= (t - r * m.h) / ((s - r) * m.h)
            w[s - (j_lo - 1)] += np.sum(gw * basis)
    keep = w != 0.0
    return ks[keep] * m.h, w[keep]


def mse_interp(m, t0, order):
    times, w = interp_weights(m, t0, order)
    c = cross_cov(m, t0, times)
    K = m.cov(times[:, None] - times[None, :])
    signal = var_y(m) - 2.0 * w @ c + w @ K @ w
    return dict(total=float(signal + m.sigma_c ** 2 * np.sum(w * w)), signal=float(signal),
                wsq=float(np.sum(w * w)), weights=w.tolist())


def interp_phase_mean(m, order, n_phase=64):
    phis = (np.arange(n_phase) + 0.5) / n_phase
    r = [mse_interp(m, window_start(m, p), order) for p in phis]
    return dict(total=float(np.mean([x["total"] for x in r])), wsq=float(np.mean([x["wsq"] for x in r])))


# ---------------------------------------------------------------------------
# 5. Consequence for the shot residual and the fused velocity.
# ---------------------------------------------------------------------------
def residual(mse):
    return math.sqrt(SIGMA_Q ** 2 + mse)


def v_scaled(mse):
    return V_RMS_REF * residual(mse) / RESIDUAL_REF


def precision(m, phi):
    """Relative change of the Wiener MSE when the panels and the alias terms double."""
    a = wiener_sampled(m, phi)["total"]
    b = wiener_sampled(m, phi, alias_m=80, panels=96)["total"]
    return abs(a - b) / b


def within(curve_x, curve_mse, target_sigma, factor=1.05):
    """First x at which sqrt(MSE) <= factor * target_sigma (None if never)."""
    ok = np.nonzero(np.sqrt(curve_mse) <= factor * target_sigma)[0]
    return None if len(ok) == 0 else float(curve_x[ok[0]])


def analyse(rate, quick=False):
    m = Model(rate)
    phi_s = m.centre_phase(TRIGGER_OFFSET)
    t0_s = window_start(m, phi_s)
    w_s = wiener_sampled(m, phi_s)
    r = dict(rate_hz=rate, sigma_c=m.sigma_c, noise_psd=m.Sn, scenario_phase=phi_s,
             var_y=var_y(m), psd_integral=psd_integral(m),
             wiener_scenario_phase=w_s["total"], wiener_alias_part=w_s["alias"],
             wiener_phase_mean=wiener_phase_mean(m, 8 if quick else 32),
             wiener_phase_min=min(wiener_sampled(m, p)["total"] for p in np.linspace(0, 1, 21)),
             wiener_phase_max=max(wiener_sampled(m, p)["total"] for p in np.linspace(0, 1, 21)),
             wiener_no_alias=wiener_no_alias(m), wiener_continuous=wiener_continuous(m),
             freq_precision=precision(m, phi_s))
    # N nearest: independent solves for a few N; the curve from one factorisation.
    n_max = int(round(0.6 * m.fs))  # +-0.3 s
    t_near = nearest_times(m, t0_s, n_max)
    order = np.argsort(np.abs(t_near - (t0_s + m.T)), kind="stable")
    curve_n = mse_nested(m, t0_s, t_near[order])
    ns = [n for n in (2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512, 768, 1024)
          if n <= n_max]
    r["nearest"] = {str(n): float(curve_n[n - 1]) for n in ns}
    r["nearest_n_max"] = n_max
    r["nearest_mse_n_max"] = float(curve_n[-1])
    n5 = within(np.arange(1, n_max + 1), curve_n, math.sqrt(w_s["total"]))
    r["nearest_n_5pct"] = None if n5 is None else int(n5)
    r["nearest_span_5pct_ms"] = None if n5 is None else 1e3 * float(
        np.max(np.abs(t_near[order][: int(n5)] - (t0_s + m.T))))
    lag, mse_l, before = lookahead_curve(m, phi_s, past_s=0.4 if not quick else 0.25)
    r["causal_before_window"] = before
    r["causal_lookahead_0"] = float(mse_l[0])
    i_lat = int(np.nonzero(lag <= LATENCY + 1e-12)[0][-1])
    r["causal_lookahead_latency"] = float(mse_l[i_lat])
    r["causal_lookahead_max"] = float(mse_l[-1])
    lag5 = within(lag, mse_l, math.sqrt(w_s["total"]))
    r["lookahead_5pct_ms"] = None if lag5 is None else 1e3 * lag5
    r["lookahead_5pct_samples"] = None if lag5 is None else int(np.nonzero(lag == lag5)[0][0])
    r["lookahead_curve"] = [[round(1e3 * float(x), 6), float(y)] for x, y in zip(lag[:41], mse_l[:41])]  # [ms, MSE]
    orders = ["linear"] + (["cubic"] if m.h <= m.T + 1e-15 else [])
    r["today"] = orders[-1]
    for o in ("linear", "cubic"):
        s = mse_interp(m, t0_s, o)
        pm = interp_phase_mean(m, o, 16 if quick else 64)
        r[o] = dict(scenario_phase=s["total"], scenario_signal=s["signal"], scenario_wsq=s["wsq"],
                    phase_mean=pm["total"], phase_mean_wsq=pm["wsq"])
    return r


def fmt_row(name, mse):
    return f"  {name:<50} {math.sqrt(mse):9.3e}  {residual(mse):9.3e}  {v_scaled(mse):7.4f}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", help="write the results to FILE")
    ap.add_argument("--quick", action="store_true", help="fewer phases and a shorter past (faster, a little less precise)")
    ap.add_argument("--rates", default=",".join(str(int(r)) for r in RATES))
    a = ap.parse_args(argv)
    try:
        rates = [float(x) for x in a.rates.split(",")]
    except ValueError:
        ap.error(f"--rates: comma-separated rates in Hz (got {a.rates!r})")
    if not all(100.0 <= r <= 4000.0 for r in rates):
        ap.error(f"--rates: each rate in [100, 4000] Hz (got {a.rates!r})")
    out = dict(sigma_a=SIGMA_A, corner_hz=CORNER_HZ, half_T_s=HALF_T, sigma_q=SIGMA_Q,
               trigger_offset_s=TRIGGER_OFFSET, latency_s=LATENCY, v_rms_ref=V_RMS_REF,
               residual_ref=RESIDUAL_REF, rates={})
    print(f"sigma_q = {SIGMA_Q:.4e} m/s^2; fused v RMS scaled from {V_RMS_REF} m/s at a residual of {RESIDUAL_REF:.3e}")
    for rate in rates:
        r = analyse(rate, a.quick)
        out["rates"][f"{int(rate)}"] = r
        print(f"\n{int(rate)} Hz: sigma_c = {r['sigma_c']:.3e} per sample, S_n = {r['noise_psd']:.3e} (m/s^2)^2/Hz, "
              f"window centre at phase {r['scenario_phase']:.3f} of a period, "
              f"int S_a df = {r['psd_integral']:.9f}, Var Y = {r['var_y']:.9f}")
        print(f"  {'estimate of the window acceleration':<50} {'RMS err':>9}  {'residual':>9}  {'v@1000s':>7}")
        print(fmt_row("Wiener, all samples (scenario phase)", r["wiener_scenario_phase"]))
        print(fmt_row("Wiener, all samples (mean over phase)", r["wiener_phase_mean"]))
        print(fmt_row("Wiener, no aliasing", r["wiener_no_alias"]))
        print(fmt_row("Wiener, continuous form (no sampling)", r["wiener_continuous"]))
        print(fmt_row(f"causal, samples to readout (+{LATENCY * 1e3:.0f} ms)", r["causal_lookahead_latency"]))
        print(fmt_row("causal, samples to window end", r["causal_lookahead_0"]))
        print(fmt_row("causal, samples to window start", r["causal_before_window"]))
        for o in ("linear", "cubic"):
            tag = " (today)" if o == r["today"] else ""
            print(fmt_row(f"{o}{tag}, scenario phase (sum w^2 {r[o]['scenario_wsq']:.3f})", r[o]["scenario_phase"]))
            print(fmt_row(f"{o}{tag}, mean over phase (sum w^2 {r[o]['phase_mean_wsq']:.3f})", r[o]["phase_mean"]))
        print(f"  aliasing: the PQ - |C|^2 term is {r['wiener_alias_part'] / r['wiener_scenario_phase']:.1e} of the MSE, "
              f"the MSE is {r['wiener_scenario_phase'] / r['wiener_no_alias'] - 1.0:+.1e} against the no-alias form; "
              f"Wiener MSE over phase {r['wiener_phase_min']:.6e} .. {r['wiener_phase_max']:.6e}; "
              f"quadrature {r['freq_precision']:.1e}")
        print("  N nearest samples: " + ", ".join(f"{n}: {math.sqrt(v):.3e}" for n, v in r["nearest"].items()))
        print(f"  within 5 % of the Wiener RMS: {r['nearest_n_5pct']} nearest samples (to +-{r['nearest_span_5pct_ms']:.1f} ms "
              f"of the centre); with the past, {r['lookahead_5pct_samples']} samples = {r['lookahead_5pct_ms']:.2f} ms "
              f"after the window's end; N = {r['nearest_n_max']}: {math.sqrt(r['nearest_mse_n_max']):.4e}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1, sort_keys=True)
            f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
