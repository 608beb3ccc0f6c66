"""Step-response metrics against closed-form responses."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.analysis import metrics as M

T = np.linspace(0.0, 10.0, 100001)


def first_order(tau=0.5, final=2.0):
    return final * (1 - np.exp(-T / tau))


def test_first_order_rise_settling_iae():
    tau, yf = 0.5, 2.0
    y = first_order(tau, yf)
    assert M.rise_time(T, y, yf) == pytest.approx(tau * math.log(9), abs=2e-4)
    assert M.settling_time(T, y, yf) == pytest.approx(tau * math.log(50), abs=2e-4)
    assert M.overshoot(T, y, yf) == 0.0
    # IAE of the error yf e^{-t/tau} is yf*tau, ISE is yf^2 tau / 2
    assert M.iae(T, y, yf) == pytest.approx(yf * tau, rel=1e-5)
    assert M.ise(T, y, yf) == pytest.approx(yf ** 2 * tau / 2, rel=1e-5)
    assert M.steady_state_error(T, y, yf) < 1e-6


def test_second_order_overshoot_and_settling():
    zeta, wn = 0.3, 4.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    phi = math.acos(zeta)
    y = 1 - np.exp(-zeta * wn * T) * np.sin(wd * T + phi) / math.sqrt(1 - zeta ** 2)
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    assert M.overshoot(T, y, 1.0) == pytest.approx(expected, rel=1e-4)
    ts = M.settling_time(T, y, 1.0)
    # the 2 % envelope bound 4/(zeta wn) is an upper bound of the true settling time
    assert 0.5 * 4 / (zeta * wn) < ts < 4 / (zeta * wn) * 1.05


def test_never_settling_and_diverged_signals():
    y = np.sin(T)
    assert M.settling_time(T, y, 0.0, band=0.1) == math.inf
    bad = first_order()
    bad[-10:] = np.nan
    assert M.max_abs(T, bad) == math.inf and M.settling_time(T, bad, 2.0) == math.inf


def test_balanced():
    small = 0.1 * np.exp(-T)
    assert M.balanced(T, [small, -small], limit=0.5, tol=0.01)
    assert not M.balanced(T, [small, np.linspace(0, 1, len(T))], limit=0.5, tol=0.01)
    assert not M.balanced(T, [small + 0.05], limit=0.5, tol=0.01)   # does not come back up


def test_reach_time_of_an_underdamped_second_order_step_is_its_closed_form():
    """y = 1 - e^(-z w t) (cos(wd t) + z/sqrt(1-z^2) sin(wd t)) first reaches 1 at
    t = (pi - atan(sqrt(1-z^2)/z)) / wd."""
    z, w = 0.5, 4.0
    wd = w * np.sqrt(1 - z * z)
    t = np.linspace(0, 5, 500001)
    y = 1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))
    expected = (np.pi - np.arctan(np.sqrt(1 - z * z) / z)) / wd
    assert M.reach_time(t, y, 1.0) == pytest.approx(expected, abs=2e-5)
    assert M.reach_time(t, 1 - np.exp(-t), 1.0) == np.inf       # a first-order lag never does


def test_correlation_of_mirror_images_and_of_a_shifted_sine():
    t = np.linspace(0, 2 * np.pi, 2001)
    assert M.correlation(np.sin(t), -0.3 * np.sin(t)) == pytest.approx(-1.0, abs=1e-12)
    # sin and cos over whole periods are uncorrelated; sin(t) vs sin(t - a): cos(a)
    assert M.correlation(np.sin(t[:-1]), np.cos(t[:-1])) == pytest.approx(0.0, abs=1e-9)
    assert M.correlation(np.sin(t[:-1]), np.sin(t[:-1] - 1.0)) == pytest.approx(np.cos(1.0), abs=1e-9)
    assert np.isnan(M.correlation(np.ones(5), np.arange(5.0)))


def test_peak_to_peak_of_a_sway_about_an_offset():
    # 0.3 + 0.002 sin(2 pi t) - 0.001 cos(6 pi t): the extremes are not those of either term
    y = 0.3 + 0.002 * np.sin(2 * np.pi * T) - 0.001 * np.cos(6 * np.pi * T)
    # on a fine grid the exact extremes of this sum, found by scipy independently
    from scipy.optimize import minimize_scalar
    f = lambda t: 0.3 + 0.002 * np.sin(2 * np.pi * t) - 0.001 * np.cos(6 * np.pi * t)
    hi = -minimize_scalar(lambda t: -f(t), bounds=(0.0, 0.5), method="bounded").fun
    lo = minimize_scalar(f, bounds=(0.5, 1.0), method="bounded").fun
    assert M.peak_to_peak(T, y) == pytest.approx(hi - lo, rel=1e-6)
    assert M.peak_to_peak(T, np.full_like(T, 0.3)) == 0.0
    assert M.peak_to_peak(T, np.array([0.0, np.nan])) == math.inf
