"""Quantization: integer primitives, Q formats, proven bounds, tables and scheduler thresholds."""

from __future__ import annotations

import math
import random
from dataclasses import replace

import numpy as np
import pytest

from amb_codegen import admit, config, design, fixed, pipeline, quantize
from amb_codegen.errors import ConfigError, DesignRejected
from amb_codegen.host import intmodel
from amb_codegen.law.scheduler import Scheduler
from tests import helpers

#: A rounded entry is within half an LSB of the designed value (plus float round-off of the
#: product g * 2^q, ~1e-16 relative of an entry < 2^31, far below 1e-6 LSB).
HALF_LSB = 0.5 + 1e-6
#: Largest relative gain error the default may report: P and D share one format (each row
#: rounds their products' sum once), so the smaller block keeps ~26 bits; with the affine form's
#: one LSB that gives ~3e-8, and 1e-7 still leaves the re-verified poles equal to the design's
#: to 6 digits (the quantized gains are re-verified in any case).
REL_GAIN_ERROR_MAX = 1e-7
#: The worst pole's radius with the quantized gains against the design's: gains within
#: REL_GAIN_ERROR_MAX move a pole near |z| = 1 by about as much (1.6e-12 seen on the default);
#: the verdicts' margins are ~1e-4 of the radius.
RADIUS_TOL = 1e-7
#: Integer interpolation position vs Scheduler.weights, in grid units: one LSB of the Q16
#: weight plus the rounding of the reciprocal (relative 2^-31 of a position <= 31).
POSITION_TOL = 2.0**-16 + 31 * 2.0**-31
SEED = 20240101


def test_integer_primitives_hand_values() -> None:
    assert fixed.asr(-1, 1) == -1  # floor, not truncation toward zero
    assert fixed.asr(-5, 1) == -3
    assert fixed.rshr(5, 1) == 3  # 2.5 -> 3
    assert fixed.rshr(-5, 1) == -2  # -2.5 -> -2: halves up
    assert fixed.rshr(-7, 2) == -2  # -1.75
    assert fixed.rshr(123, 0) == 123
    assert fixed.sat(7, 5) == 5 and fixed.sat(-7, 5) == -5 and fixed.sat(3, 5) == 3
    assert fixed.round_half_up(0.5) == 1
    assert fixed.round_half_up(-0.5) == 0
    assert fixed.round_half_up(2.4999) == 2
    assert fixed.round_half_up(-2.5001) == -3


def test_sum_narrowing_hand_values() -> None:
    lim = fixed.SUM_MAX  # 2^30 - 1
    assert fixed.sum_sat(lim) == lim
    assert fixed.sum_sat(-(2**30)) == -lim  # symmetric
    assert fixed.sum_sat(-lim) == -lim
    assert fixed.sum_sat(2**30) == lim
    assert fixed.sum_sat(-(2**30) - 1) == -lim
    assert fixed.sum_sat(2**61) == lim and fixed.sum_sat(-(2**61)) == -lim


def test_sum_narrowing_never_changes_a_reference(
    default_q: tuple[config.Config, design.Design, quantize.Quantized],
) -> None:
    """The row's narrowed sum gives the reference, its saturation flags and the transfer's
    clamp that the unnarrowed sum gives, for any sum and any integrator and transfer within
    their clamps (the quantizer's accumulator bound keeps those within int32)."""
    _, _, q = default_q
    lim = q.limits
    rng = np.random.default_rng(SEED)
    arith = fixed
    s_uA = arith.rshr(lim.s_max, lim.frac_bits)
    for _ in range(20_000):
        v = int(rng.integers(-(2**61), 2**61)) >> int(rng.integers(0, 40))
        rest = int(rng.integers(-s_uA - lim.transfer_max, s_uA + lim.transfer_max + 1))
        last = int(rng.integers(-lim.iref_max, lim.iref_max + 1))
        acc = arith.sum_sat(v) + rest
        assert abs(acc) <= arith.INT32_MAX
        u_full, u = -(v + rest), -acc
        assert arith.sat(u, lim.iref_max) == arith.sat(u_full, lim.iref_max)
        assert (abs(u) > lim.iref_max) == (abs(u_full) > lim.iref_max)
        assert arith.sat(u - last, lim.transfer_max) == arith.sat(u_full - last, lim.transfer_max)


def test_raw_limit_never_wider_than_declared() -> None:
    assert fixed.raw_limit(500e-6, 10**9) == 500_000
    assert fixed.raw_limit(1047.2, 1000) == 1_047_200
    # 0.3 is 0.29999999999999998890 in binary: 2.9999... counts floor to 2, never 3
    assert fixed.raw_limit(0.3, 10) == 2


def test_frac_bits_from_entry_range() -> None:
    ones = np.ones((1, 1, 4))
    assert quantize.gains.frac_bits(ones, 1) == 30  # 2^30 <= INT32_MAX < 2^31
    assert quantize.gains.frac_bits(1.5 * ones, 1) == 30  # 1.5 * 2^30 = 1.61e9 fits
    assert quantize.gains.frac_bits(2.0 * ones, 1) == 29  # 2^31 does not fit int32


def test_frac_bits_from_accumulator_bound() -> None:
    # four entries of 1.0 against inputs up to 2^30: 4 * 2^q * 2^30 <= 2^60 -> q <= 28
    assert quantize.gains.frac_bits(np.ones((1, 1, 4)), 2**30) == 28


@pytest.fixture(scope="module")
def default_q() -> tuple[config.Config, design.Design, quantize.Quantized]:
    cfg = helpers.default()
    des = design.design(cfg)
    return cfg, des, quantize.quantize(cfg, des)


def test_limits_of_the_default(
    default_q: tuple[config.Config, design.Design, quantize.Quantized],
) -> None:
    _, _, q = default_q
    lim = q.limits
    # the default configuration: 500 um, 8 A, 1047.2 rad/s, 4 A, 2 A, divider 10
    assert (lim.pos_max, lim.cur_max, lim.omega_max) == (500_000, 8_000_000, 1_047_200)
    assert (lim.iref_max, lim.divider) == (4_000_000, 10)
    # the detector: allowance 0.1 A, 3 flag periods, slew 5 kA/s * 100 us = 0.5 A a period,
    # lag step 1 - exp(-2 pi 1500 Hz 100 us) = 0.61034 in Q16
    d = lim.detector
    assert (d.allowance, d.amp_periods, d.slew) == (100_000, 3, 500_000)
    assert d.alpha_q == round((1.0 - math.exp(-2.0 * math.pi * 1500.0 * 1e-4)) * 65536)
    # the integrator format uses the most fraction bits with which 2 A still fits int32
    assert lim.s_max == 2_000_000 << lim.frac_bits <= fixed.INT32_MAX
    assert 2_000_000 << (lim.frac_bits + 1) > fixed.INT32_MAX


def test_entries_within_half_lsb_of_the_design(
    default_q: tuple[config.Config, design.Design, quantize.Quantized],
) -> None:
    _, des, q = default_q
    for name, ms in des.modes.items():
        t = q.modes[name]
        sets = np.asarray(t.rounded, dtype=float)
        r = t.rows
        blocks = {
            t.p: (sets[:, : 4 * r], ms.P.reshape(len(t.sets), -1)),
            t.d: (sets[:, 4 * r : 8 * r], ms.D.reshape(len(t.sets), -1)),
            t.i: (sets[:, 8 * r :], ms.I.reshape(len(t.sets), -1)),
        }
        finest: dict[str, bool] = {}
        for fmt, (ints, designed) in blocks.items():
            assert np.abs(ints).max() <= fixed.INT32_MAX
            err_lsb = np.abs(ints - designed / fmt.lsb)
            assert err_lsb.max() <= HALF_LSB, fmt.name
            # one more bit would overflow an entry, or the dot product's bound (inputs up to
            # the term's input range) would pass 2^60
            block = fmt.name.split(".")[1]
            term = next(b for b in t.law.blocks if str(b.block) == block)
            in_max = term.input_factor() * q.limits.pos_max
            l1 = np.abs(ints).reshape(len(t.sets), r, -1).sum(axis=2).max()
            finest[block] = bool(
                np.abs(designed / fmt.lsb).max() * 2 > fixed.INT32_MAX
                or 2 * l1 * in_max > fixed.ACC_TERM_MAX
            )
            assert fmt.rel_error <= REL_GAIN_ERROR_MAX
            # P and D are rounded into whole uA in one sum, I into the integrators' format
            into = 0 if term.summed else q.limits.frac_bits
            assert fmt.shift == fmt.frac_bits - into >= 0
        # the format is the finest possible: I's own; P and D share one, the finest both fit
        assert finest["I"], name
        assert t.p.frac_bits == t.d.frac_bits and (finest["P"] or finest["D"]), name


def test_bounds_hold_recomputed_from_the_tables(
    default_q: tuple[config.Config, design.Design, quantize.Quantized],
) -> None:
    _, _, q = default_q
    assert all(b.ok for b in q.bounds)
    lim = q.limits
    for t in q.modes.values():
        for s in t.sets:
            for r in range(t.rows):
                p = s[4 * r : 4 * r + 4]
                d = s[t.law.offset("D") + 4 * r : t.law.offset("D") + 4 * r + 4]
                i = s[
                    t.law.offset("I") + t.law.width("I") * r : t.law.offset("I")
                    + t.law.width("I") * (r + 1)
                ]
                assert sum(map(abs, p)) * lim.pos_max <= fixed.ACC_TERM_MAX
                assert sum(map(abs, d)) * 2 * lim.pos_max <= fixed.ACC_TERM_MAX
                assert sum(map(abs, i)) * lim.pos_max <= fixed.ACC_TERM_MAX
    # three terms of the law's int64 sum plus their rounding stay below 2^62 < 2^63
    assert 3 * fixed.ACC_TERM_MAX + lim.s_max < fixed.ACC_SUM_MAX < 2**63


def test_quantized_gains_pass_verification(default_build: pipeline.Run) -> None:
    qver, ref_ver = default_build.requantized, default_build.verification
    assert qver is not None and ref_ver is not None
    assert qver.passed
    for name, m in qver.modes.items():
        ref = ref_ver.modes[name]
        assert abs(m.worst.abs_z - ref.worst.abs_z) < RADIUS_TOL, name


def test_table_words_of_the_default(
    default_q: tuple[config.Config, design.Design, quantize.Quantized],
) -> None:
    _, _, q = default_q
    # normal: P and I constant over the speed and half of every block 0 (the planes are
    # coupled only by the gyroscopic D entries, which are proportional to the speed): 24
    # constants and 8 affine entries of two coefficients; faults: 32 speeds x (8 + 8 + 4)
    assert q.gain_words == (24 + 8 * 2) * 2 + 2 * 32 * 20 * 2
    # scheduler: mid (32), hold_lo (32), hold_hi (32) int32
    assert q.sched.words == 3 * 32 * 2
    assert q.table_words <= quantize.TABLE_WORDS_MAX


def test_out_of_range_configuration_is_rejected(
    default_q: tuple[config.Config, design.Design, quantize.Quantized],
) -> None:
    """The loader refuses these first; the quantizer still refuses a Config built without it."""
    cfg, des, _ = default_q
    wide = replace(cfg, limits=replace(cfg.limits, sensor_range=10.0))
    with pytest.raises(DesignRejected, match="pos range"):
        quantize.quantize(wide, des)
    tiny = replace(cfg, limits=replace(cfg.limits, integrator_max=1e-7))
    with pytest.raises(ConfigError) as info:
        quantize.quantize(tiny, des)
    assert info.value.key == "limits.integrator_max"


def _scheduler(cfg: config.Config) -> Scheduler:
    return Scheduler(design.table_speeds(cfg), cfg.schedule.method, cfg.schedule.hysteresis)


def test_nearest_thresholds_equal_scheduler_hold(
    default_q: tuple[config.Config, design.Design, quantize.Quantized],
) -> None:
    cfg, _, q = default_q
    sc, tables = _scheduler(cfg), q.sched
    rng = random.Random(SEED)
    edges = [*tables.mid, *tables.hold_lo, *tables.hold_hi]
    speeds = {e + d for e in edges for d in range(-2, 3)} | {
        rng.randint(0, tables.hold_hi[-1]) for _ in range(3000)
    }
    speeds = {w for w in speeds if 0 <= w <= q.limits.omega_max}
    for w in sorted(speeds):
        phys = quantize.thresholds.omega_phys(w)
        assert intmodel.select_index(tables, 0, w, True) == sc.nearest(phys), w
        near = sc.nearest(phys)
        held = range(max(near - 2, 0), min(near + 3, tables.points))  # in and out of band
        for j in [*held, 0, tables.points - 1]:
            assert intmodel.select_index(tables, j, w, False) == sc.hold(j, phys), (w, j)


def test_interpolation_position_equals_scheduler_weights() -> None:
    cfg = helpers.from_text(
        config.default_text().replace('method = "nearest"', 'method = "interpolate"')
    )
    q = quantize.quantize(helpers.pinned(cfg), design.design(cfg))
    sc = _scheduler(cfg)
    rng = random.Random(SEED)
    for w in [0, q.limits.omega_max, *(rng.randint(0, q.limits.omega_max) for _ in range(3000))]:
        j, t = intmodel.grid_position(q.sched, w)
        jf, tf = sc.weights(quantize.thresholds.omega_phys(w))
        assert 0 <= j <= q.sched.points - 2 and 0 <= t <= 1 << fixed.T_BITS
        assert abs((j + t / 2**fixed.T_BITS) - (jf + tf)) <= POSITION_TOL, w


def test_dequantize_reads_the_tables_back(
    default_q: tuple[config.Config, design.Design, quantize.Quantized],
) -> None:
    _, des, q = default_q
    ms = des.modes["fault_A"]
    t = q.modes["fault_A"]
    back = quantize.dequantize(t, ms)
    assert back.P[3, 1, 2] == t.sets[3][4 + 2] * t.p.lsb
    assert back.D[5, 0, 1] == t.sets[5][t.law.offset("D") + 1] * t.d.lsb
    assert back.I[7, 1, 0] == t.sets[7][t.law.offset("I") + 2] * t.i.lsb
    assert back.K is ms.K
    # a changed table changes the read-back gains
    bad = replace(t, sets=tuple(tuple(0 for _ in s) for s in t.sets))
    assert not quantize.dequantize(bad, ms).P.any()


def test_board_constants_of_the_default() -> None:
    bc = quantize.board.board(admit.load(None))
    assert bc.adc_tbprd == 14999  # 15 000 clocks of 150 MHz = 100 us (SPRUFB0)
    assert bc.ref_tbprd == 1500 and bc.ref_frequency == 50e3
    assert bc.speed_brr == 40 and abs(bc.speed_baud / 115200 - 1) < 0.01
    assert bc.speed_timeout == 1000
    # code 2048 is 0 m / 0 A, the ends are -/+ the ranges of the signal chains
    assert [bc.pos.apply(0, c) for c in (0, 2048, 4095)] == [-500_000, 0, 499_756]
    assert [bc.cur.apply(0, c) for c in (0, 2048, 4095)] == [-8_000_000, 0, 7_996_094]
    assert quantize.board.board_refs(bc, (0, 4_000_000, -4_000_000, 10**9)) == (
        750,
        1350,
        150,
        1500,
    )


def test_affine_is_round_of_the_line() -> None:
    """(x * G + B) >> s equals round(x * slope + intercept) up to the format's rounding."""
    rng = random.Random(SEED)
    for _ in range(200):
        slope = rng.uniform(-1e5, 1e5)
        icpt = rng.uniform(-1e8, 1e8)
        a = quantize.board.affine((slope,), (icpt,), 4095)
        for x in (0, 1, 2048, 4095):
            exact = x * slope + icpt
            err = a.apply(0, x) - exact
            # half an output LSB plus the Q format's resolution over the input range
            assert (
                -0.5 - 1e-6 * abs(exact) - 4096 * 2.0**-a.shift <= err < 0.5 + 4096 * 2.0**-a.shift
            )


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("Ts = 100e-6", "Ts = 100.003e-6", "sampling.Ts"),  # not whole 150 MHz clocks
        ("Ts = 100e-6", "Ts = 1e-3", "sampling.Ts"),  # more than one ePWM period holds
        ("speed_baud = 115200", "speed_baud = 2000000", "board.speed_baud"),  # 17 % off
    ],
)
def test_board_rates_the_clocks_cannot_make(old: str, new: str, key: str) -> None:
    text = config.default_text()
    assert old in text
    with pytest.raises(ConfigError) as info:
        helpers.from_text(text.replace(old, new))  # the loader calls the same functions
    assert info.value.key == key
    default = admit.load(None)
    Ts = float(new.split(" = ")[1]) if key == "sampling.Ts" else default.Ts
    baud = int(new.split(" = ")[1]) if key == "board.speed_baud" else default.board.speed_baud
    cfg = replace(default, Ts=Ts, board=replace(default.board, speed_baud=baud))
    with pytest.raises(ConfigError) as info:
        quantize.board.board(cfg)
    assert info.value.key == key


def test_speed_timeout_must_fit_the_period_counter() -> None:
    text = config.default_text().replace("Ts = 100e-6", "Ts = 40e-6")
    assert quantize.board.board(helpers.from_text(text)).speed_timeout == 2500
    slow = helpers.from_text(text)
    slow = replace(slow, board=replace(slow.board, speed_timeout=5.0))  # 125 000 periods
    with pytest.raises(ConfigError) as info:
        quantize.board.board(slow)
    assert info.value.key == "board.speed_timeout"
