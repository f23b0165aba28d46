#!/usr/bin/python3
"""scripts/window_limit.py: the frequency-domain Wiener limit of the window
prediction equals the time-domain conditioning on a long finite record, the
finite-record MSE never grows with the number of samples, and the linear
interpolation's MSE matches a Monte Carlo of that estimator on a simulated
Gauss-Markov truth plus white noise. numpy; a few seconds."""
import importlib.util
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SPEC = importlib.util.spec_from_file_location(
    "window_limit", os.path.join(HERE, "..", "..", "scripts", "window_limit.py"))
wl = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(wl)

failures = 0


def check(ok, what):
    global failures
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures += 1


# --- 1. Frequency domain against time domain --------------------------------
# Both compute Var(Y | all samples). Numerical error, relative to the MSE
# (~3.5e-7 m^2/s^4): the frequency quadrature and alias sum change by
# < 1e-9 when both are doubled (window_limit.precision); the record is cut at
# +-0.4 s, where the optimal weights have decayed by e^{-2 pi f_x t / sqrt 2}
# ~ 1e-12 (f_x = 16 Hz, where S_a = S_n); the Cholesky pivot carries
# ~ n eps (1 + sum|w|)^2 ~ 2e-13 absolute = 6e-7 relative at n = 160.
# Tolerance 1e-5: above all of these, and 20x below the aliasing term at
# 200 Hz (2.1e-4 of the MSE), so a limit that left out the aliasing (or got a
# PSD convention wrong, an O(1) factor) fails.
TOL_FD_TD = 1e-5
m200 = wl.Model(200.0)
for phi in (0.46, 0.0, 0.75):
    fd = wl.wiener_sampled(m200, phi)["total"]
    td = wl.mse_nearest(m200, phi, 160)
    rel = abs(fd - td) / td
    check(rel < TOL_FD_TD, f"200 Hz, phase {phi}: Wiener {math.sqrt(fd):.6e} vs 160 nearest samples "
                           f"{math.sqrt(td):.6e} (MSE rel diff {rel:.1e} < {TOL_FD_TD:g})")
# The tolerance resolves the aliasing: the no-alias form must miss it.
na = wl.wiener_no_alias(m200)
td = wl.mse_nearest(m200, 0.46, 160)
check(abs(na - td) / td > 10 * TOL_FD_TD,
      f"200 Hz: the no-alias form differs by {abs(na - td) / td:.1e} (> {10 * TOL_FD_TD:g}: the test sees aliasing)")
m1k = wl.Model(1000.0)
fd = wl.wiener_sampled(m1k, 0.3)["total"]
td = wl.mse_nearest(m1k, 0.3, 500)
check(abs(fd - td) / td < TOL_FD_TD,
      f"1 kHz, phase 0.3: Wiener vs 500 nearest samples, MSE rel diff {abs(fd - td) / td:.1e}")

# --- 2. The finite-record MSE is non-increasing in N ------------------------
# Each N solved on its own (its own joint Cholesky), so the property is not
# built in. Rounding: ~ n eps (1 + sum|w|)^2 < 1e-13 absolute for n <= 48;
# allowed rise 1e-12 (3e-6 of the MSE).
for phi in (0.46, 0.1):
    prev = math.inf
    worst = -math.inf
    for n in range(1, 49):
        v = wl.mse_nearest(m200, phi, n)
        worst = max(worst, v - prev)
        prev = v
    check(worst <= 1e-12, f"200 Hz, phase {phi}: MSE(N+1) - MSE(N) <= {worst:.1e} for N = 1..48 (<= 1e-12)")


# --- 3. Linear interpolation: analytic MSE against a Monte Carlo -------------
# The truth by the exact discretisation of the state [a, da/dt] (its own
# Phi(h) and Qd(h) = int_0^h Phi(s) B B' Phi(s)' q ds, not R(tau)), Y by
# Simpson on 64 sub-steps d of the window (g is linear on each panel; a is
# C^1 with a Brownian-like slope, so a panel errs by ~ d^2 sqrt(q d) / T ~
# 5e-9 m/s^2 and the window by ~ 3e-8: 1e-9 of the MSE),
# the estimate by interpolating the noisy samples linearly at the same nodes
# (exact: the interpolant times g is quadratic per panel and the sample
# instants are panel boundaries). The error e = Y_hat - Y is zero-mean
# Gaussian, so n mean(e^2) / MSE ~ chi^2_n: relative sd sqrt(2/n) = 0.32 %
# at n = 2e5; tolerance 4 sd = 1.26 %. Seeded: deterministic.
def gm_step(omega, q, h):
    e = math.exp(-omega * h)
    phi = e * np.array([[1.0 + omega * h, h], [-omega * omega * h, 1.0 - omega * h]])
    s, w = wl.gl_panels([0.0, h])
    col = np.exp(-omega * s)[None, :] * np.array([s, 1.0 - omega * s])  # Phi(s) B
    qd = q * (col * w[None, :]) @ col.T
    return phi, np.linalg.cholesky(qd)


def mc_linear(m, t0, n, seed):
    rng = np.random.default_rng(seed)
    q = 4.0 * m.omega ** 3 * m.sigma_a ** 2
    k0 = math.floor(t0 / m.h + 1e-12)
    k1 = math.ceil((t0 + 2.0 * m.T) / m.h - 1e-12)
    samples = np.arange(k0, k1 + 1) * m.h
    nodes = t0 + np.arange(65) * (2.0 * m.T / 64)
    times = np.unique(np.round(np.concatenate([samples, nodes]), 15))
    x = np.empty((2, n))
    x[0] = m.sigma_a * rng.standard_normal(n)             # stationary a
    x[1] = m.omega * m.sigma_a * rng.standard_normal(n)   # stationary da/dt
    a = {times[0]: x[0].copy()}
    for t_prev, t in zip(times[:-1], times[1:]):
        phi, L = gm_step(m.omega, q, t - t_prev)
        x = phi @ x + L @ rng.standard_normal((2, n))
        a[t] = x[0].copy()
    key = lambda t: times[np.argmin(np.abs(times - t))]
    obs = np.array([a[key(t)] for t in samples]) + m.sigma_c * rng.standard_normal((len(samples), n))
    simpson = np.array([1.0] + [4.0 if j % 2 else 2.0 for j in range(1, 64)] + [1.0]) * (2.0 * m.T / 64) / 3.0
    y = np.zeros(n)
    y_hat = np.zeros(n)
    for j, t in enumerate(nodes):
        wj = simpson[j] * m.g(t - t0)
        y += wj * a[key(t)]
        i = min(int(np.searchsorted(samples, t, side="right")) - 1, len(samples) - 2)
        u = (t - samples[i]) / m.h
        y_hat += wj * ((1.0 - u) * obs[i] + u * obs[i + 1])
    e = y_hat - y
    return float(np.mean(e * e))


N_MC = 200_000
TOL_MC = 4.0 * math.sqrt(2.0 / N_MC)
for seed, offset in ((11, wl.TRIGGER_OFFSET), (12, 4.0e-3)):  # the scenario's window; one across a sample
    t0 = 1.0 + offset  # sample instants at k h, t0 past sample 200
    mse = wl.mse_interp(m200, t0, "linear")["total"]
    mc = mc_linear(m200, t0, N_MC, seed)
    rel = mc / mse - 1.0
    check(abs(rel) < TOL_MC, f"200 Hz linear, window at +{offset * 1e3:.1f} ms: analytic RMS {math.sqrt(mse):.5e}, "
                             f"Monte Carlo {math.sqrt(mc):.5e} (MSE rel diff {rel:+.2%}, tolerance {TOL_MC:.2%})")

print("window_limit: %d failure(s)" % failures)
sys.exit(1 if failures else 0)
