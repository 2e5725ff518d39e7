"""The bending filter (the 2014 paper's eq. 23, :mod:`amb_codegen.law.bending`): the discrete
filter against the closed form, the integer filter's step and frequency response against the
discretized transfer function computed here independently (scipy's bilinear transform), its
proven bounds against worst-case inputs, no kick after ``amb_init``, the C bit for bit against
the integer model, the configuration's checks and the linear view in series in the law."""

from __future__ import annotations

import dataclasses
import math
import re
from typing import cast

import numpy as np
import pytest
import scipy.signal

from amb_codegen import config, pipeline, quantize, verify
from amb_codegen.emit import render
from amb_codegen.errors import ConfigError
from amb_codegen.host.harness import CController
from amb_codegen.host.intmodel import IntController
from amb_codegen.interface import LAW_MODES
from amb_codegen.law import bending
from amb_codegen.law.description import describe
from amb_codegen.law.statespace import Controller, controller
from amb_codegen.quantize.bending import bending_term, impulse_response, l1_norm
from amb_codegen.quantize.filter import configured
from amb_codegen.verify import detection
from amb_codegen.verify.loops import Loops
from tests import cbuild, helpers
from tests.sequences import SEED, compare, full_range_blocks, random_blocks

TS = 100e-6
#: The default's position range [nm] (limits.sensor_range 500 um).
POS_MAX = 500_000
_KEYS = config.SCHEMA["bending_filter"].keys
#: The shipped parameters of the normal mode (eq. 23's f_f, D, f_n, D_n, f_d, D_d; prewarped
#: at 840 Hz).
P = bending.BendingParams(
    *(
        _KEYS[f.name].default[0]
        for f in dataclasses.fields(bending.BendingParams)
        if f.name != "prewarp_hz"
    ),
    _KEYS["prewarp_hz"].default,
)
#: A sharper variant: a lightly damped lead-lag (large coefficients and gain, the bounds'
#: hard case).
SHARP = bending.BendingParams(1500.0, 0.3, 600.0, 0.05, 1800.0, 0.1, 840.0)
STATE = ("bf_x1", "bf_x2", "bf_w1", "bf_w2", "bf_v1", "bf_v2")


def _scipy_biquads(p: bending.BendingParams) -> list[tuple[np.ndarray, np.ndarray]]:
    """Eq. 23's sections by scipy's bilinear transform at the prewarped rate: Tustin with
    prewarping is the bilinear transform with ``fs' = w / (2 tan(w Ts / 2))``."""
    w = 2 * math.pi * p.prewarp_hz
    fs = w / (2.0 * math.tan(w * TS / 2.0))
    wf, wn, wd = (2 * math.pi * f for f in (p.lowpass_hz, p.numerator_hz, p.denominator_hz))
    lp = scipy.signal.bilinear([wf * wf], [1.0, 2 * p.lowpass_damping * wf, wf * wf], fs)
    ll = scipy.signal.bilinear(
        [wd * wd / (wn * wn), 2 * p.numerator_damping * wd * wd / wn, wd * wd],
        [1.0, 2 * p.denominator_damping * wd, wd * wd],
        fs,
    )
    return [(np.asarray(lp[0]), np.asarray(lp[1])), (np.asarray(ll[0]), np.asarray(ll[1]))]


def _run(term: bending.BendingFilter, ys: np.ndarray) -> tuple[np.ndarray, dict[str, list[int]]]:
    """The integer filter on one channel's positions ``ys`` [nm] (primed at ``ys[0]``)."""
    state = {n: [0] * 4 for n in STATE}
    out = np.zeros(len(ys))
    for k, y in enumerate(ys):
        sig = {"y": [int(y), 0, 0, 0]}
        term.int_filter(state, sig, k == 0)
        out[k] = sig["y"][0]
    return out, state


def test_discrete_filter_is_eq23_at_dc_and_the_prewarp_frequency() -> None:
    """Tustin maps s = 0 to z = 1 and, prewarped, j w_p to e^(j w_p Ts): the responses agree
    there to the rounding of the coefficients (2^-29 relative at Q29: 1e-7 allowed)."""
    term = bending_term((P,), TS, POS_MAX)
    for f in (0.0, P.prewarp_hz):
        z = np.exp(2j * np.pi * np.array([f]) * TS)
        got = term.discrete_response(z)[0]
        want = bending.response(P, np.array([f]))[0]
        assert abs(got - want) <= 1e-7 * max(1.0, abs(want)), (f, got, want)


@pytest.mark.parametrize("p", [P, SHARP], ids=["default", "sharp"])
def test_integer_frequency_response_is_the_discretized_eq23(p: bending.BendingParams) -> None:
    """A sine of 100 um through the integer filter: the least-squares amplitude and phase equal
    those of scipy's bilinear sections. The output is rounded to 1 nm (+-0.5 nm a sample) and
    the internal signals to 2^-frac nm; fitted over 2000 periods the rounding moves the fit by
    well under 0.05 nm, so 0.5 nm of 100 um (5e-6) in amplitude and phase is ample; the Q29
    coefficients move the response by < 1e-7."""
    term = bending_term((p,), TS, POS_MAX)
    secs = _scipy_biquads(p)
    amp, n, skip = 100_000.0, 3000, 1000
    k = np.arange(n)
    for f in (100.0, 840.0, 2500.0):
        ys = np.round(amp * np.sin(2 * np.pi * f * TS * k))
        out, _ = _run(term, ys)
        want = ys.astype(float)
        for b, a in secs:
            want = scipy.signal.lfilter(b, a, want, zi=scipy.signal.lfilter_zi(b, a) * want[0])[0]
        # the steady state: fit both to the sine and the cosine of f
        M = np.column_stack([np.sin(2 * np.pi * f * TS * k), np.cos(2 * np.pi * f * TS * k)])
        g = np.linalg.lstsq(M[skip:], out[skip:], rcond=None)[0]
        h = np.linalg.lstsq(M[skip:], want[skip:], rcond=None)[0]
        assert np.max(np.abs(g - h)) <= 0.5, (f, g, h)


@pytest.mark.parametrize("p", [P, SHARP], ids=["default", "sharp"])
def test_integer_step_response_is_the_discretized_eq23(p: bending.BendingParams) -> None:
    """A step of 50 um from rest at 0 (its overshoot stays inside the range): every period's
    integer output is scipy's response rounded to the nm, within 0.5 nm + what the internal
    roundings add: each section's output rounding (< 2^-(frac+1) nm a period) through
    ``1 / A(z)`` and the next section (bounded by the l1 norms: 0.1 nm for the default, 4 nm
    for the sharp variant's 5 fraction bits and large gain), and the coefficients' 2^-27."""
    term = bending_term((p,), TS, POS_MAX)
    step = 50_000
    ys = np.array([0] + [step] * 400, dtype=float)
    out, _ = _run(term, ys)
    want = ys
    for b, a in _scipy_biquads(p):
        want = scipy.signal.lfilter(b, a, want)
    lp, ll = term.sets[0].lowpass.real(term.coef_bits), term.sets[0].leadlag.real(term.coef_bits)
    internal = l1_norm((1.0, 0.0, 0.0), lp[1]) * l1_norm(*ll) + l1_norm((1.0, 0.0, 0.0), ll[1])
    tol = 0.5 + internal * 2.0 ** -(term.frac_bits + 1) + step * 1e-7
    assert np.max(np.abs(out - want)) <= tol, (np.max(np.abs(out - want)), tol)
    # settled: the unit DC gain (exact at rest, :func:`test_no_kick_and_exact_rest`) up to
    # the roundings' limit cycle, which the same tolerance bounds
    assert abs(out[-1] - step) <= tol


def test_no_kick_and_exact_rest() -> None:
    """Primed at the measured position the filter is at rest: its output is the input in the
    first period and in every period after while the input stays."""
    term = bending_term((SHARP,), TS, POS_MAX)
    for y0 in (-POS_MAX, -12345, 0, 7, POS_MAX):
        out, state = _run(term, np.full(50, y0))
        assert np.all(out == y0)
        assert all(state[n][0] == y0 << term.frac_bits for n in STATE)


@pytest.mark.parametrize("p", [P, SHARP], ids=["default", "sharp"])
def test_bounds_hold_the_worst_case_input(p: bending.BendingParams) -> None:
    """The input that maximises each output (full range with the sign of the reversed impulse
    response, then held) stays within the proven bounds, which are not loose by more than the
    product of the two sections' norms over the cascade's norm (and int32)."""
    term = bending_term((p,), TS, POS_MAX)
    for bound in term.bounds():
        assert bound[1] <= bound[2], bound
    n = 300
    secs = [term.sets[0].lowpass.real(term.coef_bits), term.sets[0].leadlag.real(term.coef_bits)]
    imp = np.zeros(n)
    imp[0] = 1.0
    h_lp = scipy.signal.lfilter(list(secs[0][0]), [1.0, *secs[0][1]], imp)
    h_all = scipy.signal.lfilter(list(secs[1][0]), [1.0, *secs[1][1]], h_lp)
    for h, what in ((h_lp, "w"), (h_all, "v")):
        ys = POS_MAX * np.where(h[::-1] >= 0, 1.0, -1.0)
        ys = np.concatenate([[0.0], ys])
        state = {k: [0] * 4 for k in STATE}
        peak = 0
        for k, y in enumerate(ys):
            term.int_filter(state, {"y": [int(y), 0, 0, 0]}, k == 0)
            peak = max(peak, abs(state[f"bf_{what}1"][0]))
        limit = term.w_max if what == "w" else term.v_max
        assert peak <= limit, (what, peak, limit)
        assert peak >= 0.95 * np.sum(np.abs(h)) * (POS_MAX << term.frac_bits), (what, peak)


def test_a_filter_beyond_the_fixed_point_is_refused() -> None:
    """A lead-lag of 2.4e7 high-frequency gain ((4900 / 1)^2) has coefficients beyond int32 at
    any Q >= 20: the admission refuses it, naming the key."""
    text = _text(True).replace("denominator_hz = ", "denominator_hz = 4900.0 #", 1)
    text = text.replace("numerator_hz = ", "numerator_hz = 1.0 #", 1)
    with pytest.raises(ConfigError, match=re.escape("big.toml: bending_filter.lowpass_hz")):
        helpers.from_text(text, "big.toml")
    helpers.from_text(text.replace("enabled = true", "enabled = false"), "off.toml")


def test_configuration_checks() -> None:
    for old, new, key in (
        ("enabled = false", "enabled = 1", "bending_filter.enabled"),
        (
            "lowpass_hz = [600.0, 0.0, 0.0]",
            "lowpass_hz = [600.0, 0.0]",
            "bending_filter.lowpass_hz",
        ),
        ("lowpass_hz = ", "lowpass_hz = 5000.0 #", "bending_filter.lowpass_hz"),
        ("numerator_damping = ", "numerator_damping = -0.1 #", "bending_filter.numerator_damping"),
        (
            "denominator_damping = ",
            "denominator_damping = 0.0 #",
            "bending_filter.denominator_damping",
        ),
    ):
        text = config.default_text()
        at = text.index("[bending_filter]")  # the section's keys (other sections have an enabled)
        with pytest.raises(ConfigError, match=re.escape(f"x.toml: {key}")):
            helpers.from_text(text[:at] + text[at:].replace(old, new, 1), "x.toml")


def _text(enabled: bool, cutoff_hz: float = 0.0) -> str:
    """The default with the filter on or off (and the derivative's cutoff pinned if given)."""
    text = config.default_text().replace("enabled = false", f"enabled = {str(enabled).lower()}")
    line = f"derivative_cutoff_hz = {cutoff_hz}"
    return re.sub(r"^derivative_cutoff_hz = .*$", line, text, count=1, flags=re.M)


@pytest.mark.parametrize("name", ["normal", "fault_A"])
def test_linear_view_is_the_law_after_the_filter(name: str) -> None:
    """``controller`` of the law with the filter is ``K(z) T(z)`` (the same law without it,
    times the implemented filter's scalar response of the law's mode), at a few
    frequencies."""
    term = bending_term((P, SHARP, SHARP), TS, POS_MAX)
    mode = LAW_MODES[name]
    rng = np.random.default_rng(SEED)
    rows = len(mode.actuators)
    gains = {
        "P": rng.normal(size=(1, rows, 4)),
        "D": rng.normal(size=(1, rows, 4)) * 1e-3,
        "I": rng.normal(size=(1, rows, len(mode.integrator_sensors))) * 1e-2,
    }
    z = np.exp(2j * np.pi * np.array([[10.0, 300.0, 840.0, 3000.0]]) * TS)
    with_f = controller(describe(mode, prefilter=term), gains, TS).response(z)
    without = controller(describe(mode), gains, TS).response(z)
    T = term.discrete_response(z[0], mode.code)
    assert not np.allclose(T, term.discrete_response(z[0], 1 - mode.code))  # the sets differ
    assert np.allclose(with_f[0], without[0] * T[:, None, None], rtol=1e-9, atol=0.0)


@pytest.fixture(scope="module")
def pair(
    default_build: pipeline.Run, tmp_path_factory: pytest.TempPathFactory
) -> tuple[CController, IntController]:
    """The default with the filter on, on the default's design (the design is rigid: the
    filter is not in it), rendered and compiled."""
    assert default_build.design is not None and default_build.cutoff is not None
    cfg = helpers.from_text(_text(True, default_build.cutoff.cutoff_hz), "bend.toml")
    q = quantize.quantize(cfg, default_build.design)
    b = cbuild.from_files(render.render(cfg, q), tmp_path_factory.mktemp("bend") / "amb", q)
    return CController.load(b.lib, b.manifest), IntController(b.quantized)


def test_c_is_bit_exact(pair: tuple[CController, IntController]) -> None:
    """Random blocks through every mode (the filter runs whatever the mode) and every
    combination of extreme inputs (the filter's saturation at the range, flagged)."""
    c, model = pair
    per_mode = compare(c, model, random_blocks(model.q, SEED + 21, 500))
    assert min(per_mode) >= 500, per_mode
    per_mode = compare(c, model, full_range_blocks())
    assert sum(per_mode) == 2 * 5 * 5 * 5 * 3


def test_saturation_at_the_range_is_flagged() -> None:
    """From rest at -range a step to +range: the default filter overshoots (its step response
    peaks above 1), so the output saturates at +range and int_filter reports it."""
    term = bending_term((SHARP,), TS, POS_MAX)
    state = {n: [0] * 4 for n in STATE}
    sig = {"y": [-POS_MAX, 0, 0, 0]}
    assert not term.int_filter(state, sig, True)
    hits = 0
    for _ in range(40):
        sig = {"y": [POS_MAX, 0, 0, 0]}
        hits += term.int_filter(state, sig, False)
        assert abs(sig["y"][0]) <= POS_MAX
    assert hits > 0


def test_default_with_the_filter_passes_the_rigid_verification(default_build: pipeline.Run) -> None:
    """The default's design with ``enabled = true``: every mode meets the verification's
    margins on the rigid plant (the filter in the verified loop: 16 more controller states)."""
    assert default_build.design is not None and default_build.cutoff is not None
    cfg = helpers.from_text(_text(True, default_build.cutoff.cutoff_hz), "bend.toml")
    law = configured(cfg, LAW_MODES["normal"])
    assert law.terms[0].series and law.n_states() == 16 + 4 + 4  # filter, derivative, I
    ver = verify.verify(cfg, default_build.design)
    assert ver.passed, [m.message for m in ver.modes.values()]


def test_no_lowpass_and_an_identity_lead_lag_is_the_identity() -> None:
    """The default fault modes' set (``lowpass_hz = 0``, f_n = f_d, D_n = D_d): the output is
    the input exactly, whatever the input, once the histories agree (from the priming on)."""
    ident = bending.BendingParams(0.0, 0.5, 1000.0, 1.0, 1000.0, 1.0, 840.0)
    term = bending_term((P, ident, ident), TS, POS_MAX)
    ys = np.random.default_rng(SEED).integers(-POS_MAX, POS_MAX, 200)
    state = {n: [0] * 4 for n in STATE}
    for k, y in enumerate(ys):
        sig = {"y": [int(y), -int(y), 0, 1]}
        term.int_filter(state, sig, k == 0, mode=1)
        assert sig["y"] == [int(y), -int(y), 0, 1]
    z = np.exp(2j * np.pi * np.array([10.0, 840.0, 3000.0]) * TS)
    assert np.allclose(term.discrete_response(z, 2), 1.0, rtol=0, atol=1e-9)
    assert np.allclose(bending.response(ident, np.array([10.0, 840.0])), 1.0)


def test_the_law_at_rest_reads_the_position() -> None:
    """The verification's rest state of the law (``controller_at_rest``: the first period
    after ``amb_init``) with the filter in front: the filter at rest at ``y0`` outputs ``y0``
    (its unit DC gain) and the integrators stay 0 although the filter feeds their rows."""
    term = bending_term((P,), TS, POS_MAX)
    mode = LAW_MODES["normal"]
    rng = np.random.default_rng(SEED + 1)
    gains = {
        "P": rng.normal(size=(1, 4, 4)),
        "D": rng.normal(size=(1, 4, 4)) * 1e-3,
        "I": rng.normal(size=(1, 4, 4)) * 1e-2,
    }
    ctl = controller(describe(mode, prefilter=term), gains, TS)

    class _Loops:
        def controller(self, Ts: float) -> Controller:
            return ctl

    y0 = np.array([[1e-5, -2e-5, 3e-6, 0.0]])
    X = detection.controller_at_rest(cast(Loops, _Loops()), TS, y0)[0, :, 0]
    _, _, C, D = term.linear(describe(mode, prefilter=term), None, TS, 1)
    assert np.allclose(C[0] @ X[:16] + D[0] @ y0[0], y0[0], rtol=1e-9, atol=1e-18)
    assert np.all(X[-4:] == 0.0)  # the integrators
    # every state but the integrators (which integrate -I y0) at its fixed point
    step = ctl.A[0] @ X + ctl.B[0] @ y0[0]
    assert np.allclose(step[:-4], X[:-4], rtol=1e-9, atol=1e-18)


def test_impulse_response_is_lfilters_to_the_bit() -> None:
    """The quantizer's own biquad recursion against ``scipy.signal.lfilter`` (the reference it
    replaces, for the start-up time): 500 random stable biquads, 4001 terms each, equal to the
    bit (the same operations in the same order)."""
    rng = np.random.default_rng(20261225)
    impulse = np.zeros(4001)
    impulse[0] = 1.0
    for _ in range(500):
        r, th = rng.uniform(0.0, 0.999), rng.uniform(0.0, math.pi)
        a = (-2.0 * r * math.cos(th), r * r)
        b = (float(rng.normal()), float(rng.normal()), float(rng.normal()))
        ref = scipy.signal.lfilter(list(b), [1.0, a[0], a[1]], impulse)
        assert np.array_equal(impulse_response(b, a, impulse.size), ref)
