"""Fault timing: time to touchdown of the floating rotor, detection and switch budget."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from amb_codegen import config
from amb_codegen.verify import touchdown
from tests import helpers, reference

#: Relative agreement of two eigenvalue computations of the same 8x8 (2x2 closed form vs LAPACK):
#: both are accurate to ~1e-13 relative; 1e-9 leaves room for the bounded search's tolerance.
EIG_RTOL = 1e-9


def closed_form_rate(cfg: config.Config) -> float:
    """sqrt of the largest eigenvalue of M^-1 B K_x B^T, per plane, for Omega = 0 (2x2 roots).

    Plane x: coordinates (beta, x_s), stiffness matrix [[a^2 kA + b^2 kB, a kA + b kB],
    [a kA + b kB, kA + kB]] divided row-wise by (I_e, m); the y plane with the y stiffnesses.
    """
    m, Ie = cfg.rotor.mass, cfg.rotor.Ie
    a, b = cfg.bearing_a.position, cfg.bearing_b.position
    best = 0.0
    for plane in (0, 1):
        kA, kB = cfg.bearing_a.kx[plane], cfg.bearing_b.kx[plane]
        s11 = (a * a * kA + b * b * kB) / Ie
        s12 = (a * kA + b * kB) / Ie
        s21 = (a * kA + b * kB) / m
        s22 = (kA + kB) / m
        tr, det = s11 + s22, s11 * s22 - s12 * s21
        lam2 = (tr + math.sqrt(tr * tr - 4.0 * det)) / 2.0
        best = max(best, math.sqrt(lam2))
    return best


def test_isotropic_growth_rate_matches_closed_form() -> None:
    cfg = helpers.table_i()
    t = touchdown.timing(cfg)
    assert t.growth_rate == pytest.approx(closed_form_rate(cfg), rel=EIG_RTOL)
    # the gyroscopic coupling only slows the growth: the worst speed is standstill
    assert t.worst_speed_rad_s == pytest.approx(0.0, abs=1e-6 * cfg.speed_max)


def test_anisotropic_rate_is_max_over_speed_range() -> None:
    cfg = config.load(None)
    t = touchdown.timing(cfg)
    assert t.growth_rate == pytest.approx(closed_form_rate(cfg), rel=EIG_RTOL)
    dense = np.linspace(0.0, cfg.speed_max, 1001)
    rates = [np.linalg.eigvals(reference.plant(cfg, float(w), "AB")[0]).real.max() for w in dense]
    assert max(rates) <= t.growth_rate * (1.0 + EIG_RTOL)


def test_time_to_touchdown_formula() -> None:
    cfg = config.load(None)
    t = touchdown.timing(cfg)
    f = cfg.fault
    expected = math.log(f.touchdown_clearance / f.initial_offset) / closed_form_rate(cfg)
    assert t.time_to_touchdown_s == pytest.approx(expected, rel=EIG_RTOL)


def test_time_to_touchdown_is_a_lower_bound_of_the_floating_rotor() -> None:
    """Release the rotor at rest, offset along its fastest unstable mode: it needs longer."""
    cfg = config.load(None)
    t = touchdown.timing(cfg)
    A, _, Cs = reference.plant(cfg, 0.0, "AB")
    w, V = np.linalg.eig(A)
    v = np.real(V[:, int(np.argmax(w.real))])
    # position part scaled so that the largest sensor deviation is the initial offset
    z0 = np.concatenate([v[:4], np.zeros(4)])
    z0 *= cfg.fault.initial_offset / np.max(np.abs(Cs @ z0))
    step = 1e-5
    Phi = scipy.linalg.expm(A * step)
    z, time = z0, 0.0
    while np.max(np.abs(Cs @ z)) < cfg.fault.touchdown_clearance:
        z = Phi @ z
        time += step
    assert time >= t.time_to_touchdown_s
    # cosh vs exp: the rest start costs at most ln 2 / lambda more
    assert time <= t.time_to_touchdown_s + math.log(2.0) / t.growth_rate + step


def test_detection_and_switch_budget() -> None:
    cfg = config.load(None)
    t = touchdown.timing(cfg)
    Ts, N = cfg.Ts, cfg.fault.residual_periods
    assert t.detection_time_s == pytest.approx((N + touchdown.DECLARE_PERIODS) * Ts)
    assert t.flag_detection_time_s == pytest.approx((1 + touchdown.DECLARE_PERIODS) * Ts)
    assert t.switch_time_s == pytest.approx(cfg.verify.delay_periods * Ts)
    assert t.margin == pytest.approx(t.time_to_touchdown_s / (t.detection_time_s + t.switch_time_s))
    assert t.ok
    assert f"{t.time_to_touchdown_s * 1e3:.2f} ms" in t.text
    assert f"{t.detection_time_s * 1e3:.2f} ms" in t.text


def test_too_slow_detection_is_not_ok() -> None:
    cfg = helpers.table_i(n="residual_periods = 20=>residual_periods = 200")
    t = touchdown.timing(cfg)
    assert not t.ok
    assert t.margin < touchdown.TOUCHDOWN_MARGIN
    assert "too late" in t.text


def test_offset_beyond_clearance_gives_zero_time() -> None:
    # the loader refuses it (fault.initial_offset); a Config built without the loader
    cfg = helpers.table_i()
    cfg = dataclasses.replace(cfg, fault=dataclasses.replace(cfg.fault, initial_offset=300e-6))
    t = touchdown.timing(cfg)
    assert t.time_to_touchdown_s == 0.0
    assert not t.ok


def test_stable_rotor_never_touches_down() -> None:
    cfg = helpers.table_i(a="kx = 30500.0=>kx = 0.0", b="kx = 67000.0               #=>kx = 0.0 #")
    t = touchdown.timing(cfg)
    # rigid-body double poles at 0: only round-off growth, touchdown practically never
    assert t.growth_rate < 1e-3
    assert t.time_to_touchdown_s > 1e3
    assert t.ok
