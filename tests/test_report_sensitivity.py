"""amb_codegen.verify.sensitivity: the loop broken at each current reference, peaks, ISO zones.

The implemented loop's sensitivity is checked against an independent construction with
python-control (ZOH by ``control.c2d``, the law realized as its own state space, the delay,
``control.feedback``), whose poles must also be the verification's closed-loop eigenvalues.
The peak search and the zones are checked on constructed loops with a known peak.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import pytest

from amb_codegen import config, design, model, verify
from amb_codegen.design import ModeSchedule
from amb_codegen.quantize.filter import configured
from amb_codegen.verify import sensitivity as sens
from tests import helpers

#: |S| from the two constructions: both are exact to round-off (expm vs c2d's expm, one LU
#: solve vs python-control's state-space evaluation), ~1e-13 observed; 1e-8 leaves room for a
#: different LAPACK without hiding a wrong sign or a missing delay (those change |S| by O(1)).
#: The diagonal of S is compared within this of the largest |S_ij| at its frequency: a solve's
#: round-off is that of the matrix, and a diagonal entry may lie below the others (to 1/5 of
#: the largest here; 9e-14 of the largest seen). Per frequency, not over the sweep: |S| falls
#: to 0.03 in the integral range from 1.8 at the peak.
FREQ_RESPONSE_RTOL = 1e-8
#: Closed-loop poles of the two constructions (|z| <= 1): round-off of two eigenvalue problems
#: of size ~20 with semisimple repeated eigenvalues (0 and 1), ~1e-14 observed.
POLE_ATOL = 1e-8
#: Refined peak against a dense independent grid: the refinement brackets the maximum to
#: 0.025 % of its frequency, where |S| is flat to ~1e-7 of its top (sensitivity module notes).
PEAK_RTOL = 1e-5
#: Known-peak loops: a bracket of 0.025 % at 2.5 kHz leaves a relative error of
#: 2k d^2 / (1-k)^2 < 1e-6 for the largest k used (0.85); the plain grid is ~1e-2 off.
KNOWN_PEAK_RTOL = 1e-5
#: The known peak's frequency (fs/4): the refinement brackets the maximum to 0.025 % of its
#: frequency (1.4e-5 off seen); 1e-3 is four brackets.
PEAK_HZ_RTOL = 1e-3
#: The frequencies where the two constructions are compared [Hz]: the integral range, the
#: rigid-body crossover, the peak region and near Nyquist.
CHECK_HZ = np.array([1.5, 5.0, 50.0, 150.0, 350.0, 1500.0, 4900.0])
#: A table speed inside the range (index into the 32 table speeds of the default).
SPEED_INDEX = 13


@pytest.fixture(scope="module")
def cfg() -> config.Config:
    return helpers.default()


@pytest.fixture(scope="module")
def des(cfg: config.Config) -> design.Design:
    return design.design(cfg)


def control_sensitivity(cfg: config.Config, ms: ModeSchedule, j: int) -> control.StateSpace:
    """``S = (I + z^-d K G)^-1`` of table speed ``j``, built with python-control alone."""
    Ts, d = cfg.Ts, cfg.verify.delay_periods
    cont = model.continuous_plant(cfg, ms.name)  # the rigid rotor
    nu = cont.B.shape[1]
    rotor = control.ss(cont.A(float(ms.speeds[j])), cont.B, cont.C, np.zeros((4, nu)))
    wa = 2.0 * np.pi * cfg.amplifier.bandwidth_hz  # each coil: wa / (s + wa)
    amp = control.ss(-wa * np.eye(nu), wa * np.eye(nu), np.eye(nu), np.zeros((nu, nu)))
    G = control.c2d(control.series(amp, rotor), Ts, "zoh")
    P, D, I = ms.P[j], ms.D[j], ms.I[j]
    E = np.eye(4)[list(ms.mode.integrator_sensors)]
    # the law v = K(z) y (u = -v): P y + (D/Ts) H(z) (1 - 1/z) y + s, s_{k+1} = s_k - I E y_k,
    # H the derivative's low-pass a / (1 - (1 - a)/z) with the firmware's a
    a = next(t for t in configured(cfg, ms.mode).terms if t.block == "D").alpha
    H = control.append(*[control.ss(control.tf([a, -a], [1.0, a - 1.0], Ts)) for _ in range(4)])
    Kd = control.ss([], [], [], D / Ts, Ts) * H
    Ki = control.ss(np.eye(nu), -I @ E, np.eye(nu), np.zeros((nu, 4)), Ts)
    K = control.parallel(control.parallel(control.ss([], [], [], P, Ts), Kd), Ki)
    delay = control.ss(np.zeros((nu, nu)), np.eye(nu), np.eye(nu), np.zeros((nu, nu)), Ts)
    L = K * G * delay if d else K * G
    return control.feedback(control.ss([], [], [], np.eye(nu), Ts), L)


def report_loop(cfg: config.Config, ms: ModeSchedule, j: int) -> tuple[sens.ImplementedLoop, int]:
    """The report's loop stack of the mode and the index of a loop at table speed ``j``."""
    loops = verify.mode_loops(cfg, ms)
    k = int(np.flatnonzero(np.isclose(loops.speeds, ms.speeds[j]))[0])
    return sens.ImplementedLoop(loops, cfg.Ts, cfg.verify.delay_periods), k


@pytest.mark.parametrize("mode", ["normal", "fault_A", "fault_B"])
def test_sensitivity_matches_python_control(
    mode: str, cfg: config.Config, des: design.Design
) -> None:
    ms = des.modes[mode]
    S = control_sensitivity(cfg, ms, SPEED_INDEX)
    ref = np.abs(S.frequency_response(2 * np.pi * CHECK_HZ).complex)  # (nu, nu, F)
    ref_diag = np.stack([ref[a, a] for a in range(ref.shape[0])], axis=1)  # (F, nu)
    loop, k = report_loop(cfg, ms, SPEED_INDEX)
    z = sens.unit_circle(CHECK_HZ, cfg.Ts)[None]
    got = np.abs(sens.axis_sensitivity(loop.response(slice(k, k + 1), z)))[0]
    scale = ref.max(axis=(0, 1))[:, None]  # the largest |S_ij| at each frequency
    err = np.abs(got - ref_diag)
    assert np.all(err <= FREQ_RESPONSE_RTOL * scale), float((err / scale).max())


@pytest.mark.parametrize("mode", ["normal", "fault_A"])
def test_sensitivity_poles_are_the_verified_closed_loop(
    mode: str, cfg: config.Config, des: design.Design
) -> None:
    ms = des.modes[mode]
    poles = np.asarray(control_sensitivity(cfg, ms, SPEED_INDEX).poles())
    loop, k = report_loop(cfg, ms, SPEED_INDEX)
    A = verify.loop_matrices(loop.loops, cfg.Ts, cfg.verify.delay_periods)[k]
    eig = np.linalg.eigvals(A)
    assert poles.size == eig.size
    dist = np.abs(poles[:, None] - eig[None, :])
    assert dist.min(axis=1).max() <= POLE_ATOL
    assert dist.min(axis=0).max() <= POLE_ATOL


def test_refined_peak_is_the_maximum(cfg: config.Config, des: design.Design) -> None:
    ms = des.modes["normal"]
    loop, k = report_loop(cfg, ms, SPEED_INDEX)
    sw = sens.sweep(loop, cfg.Ts, sens.frequency_grid(cfg.Ts), chunk=8)
    S = control_sensitivity(cfg, ms, SPEED_INDEX)
    # up to just below Nyquist (python-control warns about pi/Ts rounded above it)
    dense = np.geomspace(sens.F_MIN_HZ, 0.5 / cfg.Ts * (1.0 - 1e-9), 20_000)
    ref = np.abs(S.frequency_response(2 * np.pi * dense).complex)
    for a in range(ms.P.shape[1]):
        top = float(ref[a, a].max())
        assert sw.peak[k, a] == pytest.approx(top, rel=PEAK_RTOL)
        at = np.abs(S.frequency_response([2 * np.pi * sw.peak_hz[k, a]]).complex)[a, a, 0]
        assert sw.peak[k, a] == pytest.approx(float(at), rel=FREQ_RESPONSE_RTOL)
        assert sw.peak[k, a] >= top * (1.0 - FREQ_RESPONSE_RTOL)


@dataclass(frozen=True)
class DelayLoop:
    """Diagonal loops ``L_jj(z) = k_j z^-2``: ``|S_jj|`` peaks at ``1/(1 - k_j)`` at fs/4.

    ``S = 1/(1 + k e^{-2j theta})`` is largest where ``e^{-2j theta} = -1``, theta = pi/2; the
    closed loop ``z^2 + k = 0`` is stable for ``k < 1``.
    """

    gains: tuple[float, ...]

    @property
    def n_loops(self) -> int:
        return 1

    @property
    def n_axes(self) -> int:
        return len(self.gains)

    def response(self, batch: slice, z: np.ndarray) -> np.ndarray:
        L = np.zeros((*z.shape, self.n_axes, self.n_axes), dtype=complex)
        for a, g in enumerate(self.gains):
            L[..., a, a] = g * z**-2
        return L


#: Known loops: gain k, peak 1/(1-k) and the zone it lies in.
KNOWN = ((0.5, "A"), (0.7, "B"), (0.77, "C"), (0.85, "D"))


def test_constructed_loop_peak_and_zone() -> None:
    Ts = 1e-4
    loop = DelayLoop(tuple(k for k, _ in KNOWN))
    sw = sens.sweep(loop, Ts, sens.frequency_grid(Ts))
    for a, (k, zone) in enumerate(KNOWN):
        peak = 1.0 / (1.0 - k)
        assert sw.peak[0, a] == pytest.approx(peak, rel=KNOWN_PEAK_RTOL)
        assert sw.peak_hz[0, a] == pytest.approx(0.25 / Ts, rel=PEAK_HZ_RTOL)
        assert sens.iso_zone(float(sw.peak[0, a])) == zone
    coarse = sens.sweep(loop, Ts, sens.frequency_grid(Ts), refine_passes=0)
    # without refinement the log grid misses the top by more than the tolerance
    assert np.max(np.abs(coarse.peak[0] / sw.peak[0] - 1.0)) > 10 * KNOWN_PEAK_RTOL


@pytest.mark.parametrize(
    ("peak", "zone"),
    [
        (0.0, "A"),
        (2.999, "A"),
        (3.0, "B"),
        (3.999, "B"),
        (4.0, "C"),
        (4.999, "C"),
        (5.0, "D"),
        (50.0, "D"),
    ],
)
def test_iso_zone_limits(peak: float, zone: str) -> None:
    assert sens.iso_zone(peak) == zone


def test_iso_zone_db_limits() -> None:
    """The zone limits are the standard's 9.5, 12 and 14 dB."""
    got = [round(20 * math.log10(lim), 1) for _, lim in sens.ZONE_LIMITS]
    assert got == [9.5, 12.0, 14.0]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1.0])
def test_iso_zone_rejects_meaningless_peaks(bad: float) -> None:
    with pytest.raises(ValueError, match="finite"):
        sens.iso_zone(bad)


def test_frequency_grid_reaches_nyquist() -> None:
    f = sens.frequency_grid(1e-4, 50)
    assert f[0] == sens.F_MIN_HZ
    assert f[-1] == pytest.approx(5000.0, rel=1e-12)
    assert np.all(np.diff(f) > 0)
