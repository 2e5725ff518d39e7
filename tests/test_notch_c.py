"""The notch's C (``templates/_term_notch.j2``, ``_controller_notch*.j2``) bit for bit against
the integer model (:class:`amb_codegen.quantize.notch_term.IntNotch` in
:class:`~amb_codegen.host.intmodel.IntController`): random blocks in every mode, and structured
runs that engage it (a synchronous orbit at a speed in the band until the fade is whole, speed
steps out of the band and back into its fades, ``speed_ok = 0`` while it runs, a fault switch
while it runs), on the default's design with force and with displacement rejection enabled."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest

from amb_codegen import config, pipeline, quantize
from amb_codegen.config import UnbalanceRejectionConfig
from amb_codegen.emit import render
from amb_codegen.host.harness import CController
from amb_codegen.host.intmodel import IntController
from amb_codegen.interface import BEARING, MODE_CODES, OMEGA_PER_RAD_S
from amb_codegen.quantize import notch_term
from amb_codegen.quantize.notch import ONE
from amb_codegen.verify import notch as vn
from tests import cbuild, helpers
from tests.sequences import SEED, Loop, Source, compare, random_blocks

#: The band and fades of the tests' notch [rad/s] (the default's speed range is 0..1047.2).
BAND, FADE = (300.0, 800.0), 50.0


@pytest.fixture(scope="module", params=["force", "displacement"])
def pair(
    default_build: pipeline.Run,
    tmp_path_factory: pytest.TempPathFactory,
    request: pytest.FixtureRequest,
) -> tuple[CController, IntController]:
    """The default (cutoff pinned) with each objective's rejection on, on the default's design:
    its notch tables, quantized, attached, rendered and compiled (displacement: a fault mode's
    notch reads the working bearing's positions and the law's input at the other two)."""
    assert default_build.design is not None and default_build.pinned is not None
    r = UnbalanceRejectionConfig(True, request.param, BAND, FADE, 20.0)
    cfg = replace(default_build.pinned, unbalance_rejection=r)
    des = default_build.design
    q = quantize.quantize(cfg, des)
    tabs = {n: vn.table(cfg, ms) for n, ms in des.modes.items()}
    q = notch_term.attach(cfg, q, {n: (t.speeds, t.T, t.reads_y) for n, t in tabs.items()})
    b = cbuild.from_files(render.render(cfg, q), tmp_path_factory.mktemp("notch") / "amb", q)
    return CController.load(b.lib, b.manifest), IntController(b.quantized)


#: The structured run's speeds [rad/s] until each period: in the band (the fade whole after
#: 0.1 s), beyond the fade-out, back, inside the fade-in (weight 0.4), below it, in the band.
SPEEDS = ((1500, 600.0), (2700, 1000.0), (3900, 600.0), (4700, 270.0), (5200, 230.0))
#: Periods without ``speed_ok`` (at 600 rad/s), and the period actuator A is declared dead.
NO_SPEED, FAULT_AT, PERIODS = (6400, 7500), 8600, 9400


def _engaging(amp_nm: float, weights: list[int]) -> Iterator[tuple[int, Source]]:
    """One block of :data:`PERIODS`: a synchronous orbit of ``amp_nm`` at bearing A (0.3 of
    it at B) at the speed in force (:data:`SPEEDS`, then 600 rad/s; healthy current loop,
    1 nm of noise), ``speed_ok = 0`` over :data:`NO_SPEED`, then actuator A dead (its coils'
    currents 0 and its fault bit) while the notch runs. ``weights`` gets the model's fade
    weight every period (the last period's)."""
    rng = np.random.default_rng(SEED + 22)
    phase = [0.0]
    a = BEARING["A"]

    def speed(k: int) -> float:
        return next((w for end, w in SPEEDS if k < end), 600.0)

    def source(k: int, loop: Loop) -> tuple[list[int], list[int], int, int, int]:
        w = speed(k)
        phase[0] += w * 100e-6
        ph = phase[0]
        s = [math.cos(ph), 0.3 * math.cos(ph + 1.0), math.sin(ph), 0.3 * math.sin(ph + 1.0)]
        pos = [round(amp_nm * v + float(rng.normal())) for v in s]
        ok = 0 if NO_SPEED[0] <= k < NO_SPEED[1] else 1
        bits = a.bit if k >= FAULT_AT else 0
        if bits:
            loop.dead = set(a.coils)
        if loop.model is not None:
            weights.append(loop.model.state["nf_w"][0])
        return pos, loop.currents(rng), round(w * OMEGA_PER_RAD_S), bits, ok

    yield PERIODS, source


def test_c_is_bit_exact_with_the_notch(pair: tuple[CController, IntController]) -> None:
    """Random blocks through every mode and the structured run: the C equals the model in
    every period (``compare`` fails at the first difference); the structured run engages the
    notch (its weight whole, then 0 while ``speed_ok`` is 0) and ends in FAULT_A."""
    c, model = pair
    per_mode = compare(c, model, random_blocks(model.q, SEED + 23, 500))
    assert min(per_mode) >= 500, per_mode
    weights: list[int] = []
    modes: list[int] = []
    per_mode = compare(c, model, _engaging(5_000.0, weights), modes=modes)
    assert modes[1 + FAULT_AT - 1] == MODE_CODES["NORMAL"], "the run is normal until the fault"
    assert per_mode[MODE_CODES["FAULT_A"]] > 500, per_mode
    # weights[k] is the weight after period k - 1; it moves by Ts / 0.1 s a period (a whole
    # fade in 1000 periods): whole at 600 rad/s, 0 beyond the fade-out (1000 > 850 rad/s),
    # whole again, 0.4 inside the fade-in (270 rad/s: (270 - 250) / 50), 0 below it (230),
    # whole at 600 rad/s, 0 without speed_ok, whole again before the fault
    at = {1400: ONE, 2600: 0, 3800: ONE, 4699: round(0.4 * ONE), 5199: 0, 6300: ONE, 7400: 0}
    got = {k: weights[k] for k in at}
    assert all(abs(got[k] - v) <= 1 << 10 for k, v in at.items()), got  # 1e-6: the rounding
    assert weights[FAULT_AT] == ONE and weights[-1] == ONE
    # it runs: the state of a 5 um orbit is far from 0 after the fault switch
    assert max(abs(v) for v in model.state["nf_re"]) > 1000 << 8


@pytest.fixture(scope="module")
def interp_pair(
    default_build: pipeline.Run,
    interpolating_build: tuple[config.Config, dict[str, bytes], quantize.Quantized],
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[CController, IntController]:
    """The default with ``schedule.method = "interpolate"`` and force rejection on over [300,
    1047.2] rad/s (the default's design's notch tables): its notch's gains linear in the speed
    between the table points (``amb_sched_grid``); the compiled C and its integer model."""
    assert default_build.design is not None
    cfg0, _, q = interpolating_build
    r = UnbalanceRejectionConfig(True, "force", (300.0, 1047.2), FADE, 20.0)
    cfg = replace(helpers.pinned(cfg0), unbalance_rejection=r)
    tabs = {n: vn.table(cfg, ms) for n, ms in default_build.design.modes.items()}
    q = notch_term.attach(cfg, q, {n: (t.speeds, t.T, t.reads_y) for n, t in tabs.items()})
    b = cbuild.from_files(render.render(cfg, q), tmp_path_factory.mktemp("nfi") / "amb", q)
    return CController.load(b.lib, b.manifest), IntController(b.quantized)


#: The interpolating run's periods: a ramp from 150 to 1047.2 rad/s (through the zero row's
#: points below the fade, the fade-in and every table point of the band), then a step down to
#: 210 rad/s (the weight fades out over 0.1 s between the zero row and the first point).
RAMP, DOWN = 4000, 1500


def _ramping(amp_nm: float, weights: list[int]) -> Iterator[tuple[int, Source]]:
    """One block of :data:`RAMP` + :data:`DOWN` periods: a synchronous orbit of ``amp_nm`` at
    bearing A (0.3 of it at B) with 1 nm of noise, healthy currents."""
    rng = np.random.default_rng(SEED + 24)
    phase = [0.0]

    def speed(k: int) -> float:
        return 150.0 + (1047.2 - 150.0) * k / RAMP if k < RAMP else 210.0

    def source(k: int, loop: Loop) -> tuple[list[int], list[int], int, int, int]:
        w = speed(k)
        phase[0] += w * 100e-6
        ph = phase[0]
        s = [math.cos(ph), 0.3 * math.cos(ph + 1.0), math.sin(ph), 0.3 * math.sin(ph + 1.0)]
        pos = [round(amp_nm * v + float(rng.normal())) for v in s]
        if loop.model is not None:
            weights.append(loop.model.state["nf_w"][0])
        return pos, loop.currents(rng), round(w * OMEGA_PER_RAD_S), 0, 1

    yield RAMP + DOWN, source


def test_c_is_bit_exact_with_the_interpolating_notch(
    interp_pair: tuple[CController, IntController],
) -> None:
    """With the ``interpolate`` scheduler (no table index: the notch's T linear in the speed
    between the two table points around it): random blocks through every mode and a run-up
    through every table point of the band, then a step down to where the fading notch reads
    the zero row and the first point: the C equals the model in every period; the run-up
    engages the notch (its weight whole) and the step down fades it out."""
    c, model = interp_pair
    term = model.q.modes["normal"].law.terms[0]
    assert isinstance(term, notch_term.IntNotch) and term.interpolates
    per_mode = compare(c, model, random_blocks(model.q, SEED + 25, 300))
    assert min(per_mode) >= 300, per_mode
    weights: list[int] = []
    compare(c, model, _ramping(5_000.0, weights))
    # weights[k] is the weight after period k - 1: whole at the ramp's end (the fade-in from
    # 250 rad/s, period 446, is whole 1000 periods later at the rate limit, Ts / 0.1 s a
    # period), then falling at that rate from the step down, period RAMP (half after 500
    # periods, within 1e-6 of the limit's rounding; 0 after 1000)
    assert weights[RAMP] == ONE
    assert abs(weights[RAMP + 500] - ONE // 2) <= 1 << 10
    assert weights[RAMP + 999] > 0 and weights[RAMP + 1000] == 0
