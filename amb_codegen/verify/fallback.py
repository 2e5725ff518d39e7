"""Speed validity in the verified loop: the fallback set of each mode and the held speed.

While ``amb_input_t.speed_ok`` is 0 the firmware ignores ``omega``: it keeps the gains of the
last valid speed for ``speed.validity.hold_time``, then switches to the mode's *fallback set*,
one set of the mode's own (quantized) table that this module proves stable over the whole
speed range ``[0, speed.max]``. The same set is in force after ``amb_init`` until the first
valid speed (a restart at speed before the first speed frame: ``omega`` reads 0), and a fault
declared meanwhile switches to the fault mode's fallback set.

Two checks, both on the loop as verified (:mod:`amb_codegen.verify.loops`: the plant with the
amplifiers' lag, the filtered derivative, the integer tables' gains, delays 0 and
``verify.delay_periods``, the margins ``verify.decay_rate_min`` and ``verify.damping_min``):

* **fallback**: each table set is screened at a few table speeds; the passing ones, best worst
  decay first, are verified on the whole fine grid (:func:`amb_codegen.verify.verify_mode`
  with that one set in force at every speed) until one passes. A mode without such a set is
  refused: no verified law would be in force after a restart without a valid speed.
* **hold**: during the hold the speed may drift by ``drift = speed.validity.rate_max x
  (hold_time + the scheduler's lag)`` (:func:`drift_rad_s`); every gain set the scheduler can
  hold is closed with the plants of the fine grid within ``drift`` of the speeds where it can
  be in force (those speeds themselves are the ordinary verification's). With a valid speed
  the drift behind the set in force is the lag's share alone, so this check covers it too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.interface import LAW_MODES
from amb_codegen.law.description import describe
from amb_codegen.law.scheduler import Scheduler, fine_grid, lag_periods
from amb_codegen.model import discretize, loop_plant
from amb_codegen.quantize.filter import configured
from amb_codegen.quantize.thresholds import hold_periods
from amb_codegen.verify import (
    Critical,
    ModeVerification,
    bands,
    fmt_bands,
    pole_metrics,
    verify_mode,
    worst_text,
)
from amb_codegen.verify.loops import Loops, loop_poles

Array = NDArray[np.float64]

#: Most candidate sets verified on the fine grid per mode (the screen ranks them; each costs
#: one fine-grid verification).
MAX_CANDIDATES = 4
#: The screen closes every set at every this many table speeds (and both ends): a cheap
#: ranking, not a verdict.
SCREEN_STRIDE = 4


@dataclass(frozen=True)
class ModeFallback:
    """Speed validity of one mode.

    Attributes
    ----------
    mode : str
    index : int or None
        Table index of the fallback set (None: no set is stable over the whole range).
    speed_rad_s : float or None
        Its table speed.
    whole : ModeVerification or None
        The verification of the fallback set (or, with no fallback, of the best screened set)
        held over the whole speed range.
    screened : tuple of int
        The table indices whose set meets the margins at every table speed.
    hold_bands : tuple of (float, float)
        Speeds at which a held set misses the margins within the drift (empty: passes).
    hold_worst : float
        Largest |z| of the hold check's loops (0 when it closes none).
    top_rad_s : float
        The top of the speed range.
    hold_fail_rad_s : float
        The smallest drift at which a held set misses its margins (inf: none within the drift).
    """

    mode: str
    index: int | None
    speed_rad_s: float | None
    whole: ModeVerification | None
    screened: tuple[int, ...]
    hold_bands: tuple[tuple[float, float], ...]
    hold_worst: float
    top_rad_s: float
    hold_fail_rad_s: float = float("inf")

    @property
    def passed(self) -> bool:
        """A fallback set exists and the held sets hold the drift."""
        return self.index is not None and not self.hold_bands

    @property
    def covered(self) -> tuple[tuple[float, float], ...]:
        """Speed intervals over which the (best) single set meets the margins."""
        w = self.whole
        if w is None:
            return ()
        return _complement(w.bands, 0.0, self.top_rad_s)


def _complement(
    bad: tuple[tuple[float, float], ...], lo: float, hi: float
) -> tuple[tuple[float, float], ...]:
    """The parts of [lo, hi] outside the (sorted, disjoint) intervals ``bad``."""
    out: list[tuple[float, float]] = []
    at = lo
    for a, b in bad:
        if a > at:
            out.append((at, a))
        at = max(at, b)
    if hi > at:
        out.append((at, hi))
    return tuple(out)


@dataclass(frozen=True)
class FallbackCheck:
    """Speed validity of every mode and the configuration it was checked for."""

    modes: dict[str, ModeFallback]
    hold_time: float
    rate_max: float
    drift_rad_s: float
    speed_max: float
    advice: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        """Every mode has a fallback set and holds the drift."""
        return all(m.passed for m in self.modes.values())

    @property
    def fallback(self) -> tuple[int, ...]:
        """The fallback index of every law mode by mode code (0 where none: refused)."""
        return tuple(
            i if (i := self.modes[n].index) is not None else 0 for n in LAW_MODES if n in self.modes
        )

    def line(self) -> str:
        """One line for the build summary."""
        parts = []
        for m in self.modes.values():
            if m.index is None or m.whole is None or m.whole.worst is None:
                parts.append(f"{m.mode} none")
                continue
            w = m.whole.worst
            parts.append(f"{m.mode} {m.speed_rad_s:.0f} rad/s set (decay {w.decay_rate:.3g} 1/s)")
        return (
            f"speed invalid: hold {self.hold_time * 1e3:g} ms (drift {self.drift_rad_s:.3g} "
            f"rad/s), then over 0-{self.speed_max:g} rad/s: " + ", ".join(parts)
        )

    def refusals(self) -> tuple[str, ...]:
        """The refusal's lines (empty when passed): summary first, then details and advice."""
        if self.passed:
            return ()
        lines: list[str] = []
        none = [m for m in self.modes.values() if m.index is None]
        held = [m for m in self.modes.values() if m.index is not None and m.hold_bands]
        if none:
            lines.append(
                "speed validity: no gain set of "
                + ", ".join(m.mode for m in none)
                + f" is stable over the whole speed range 0-{self.speed_max:g} rad/s (needed "
                "while speed_ok is 0, also after a restart before the first valid speed)"
            )
        for m in none:
            if m.whole is None:
                lines.append(f"{m.mode}: no table set meets the margins at every table speed")
                continue
            cov = fmt_bands(m.covered) or "nowhere"
            k = m.whole.worst
            where = f"; {worst_text(m.whole)}" if k is not None else ""
            lines.append(f"{m.mode}: the best single set covers {cov}{where}")
        for m in held:
            lines.append(
                f"speed validity: {m.mode}: a held gain set misses its margins within "
                f"{self.drift_rad_s:.3g} rad/s (speed.validity.rate_max x hold_time and the "
                "scheduler's lag) at "
                f"{fmt_bands(m.hold_bands)}; worst |z| = {m.hold_worst:.7f}"
            )
        if held:
            lines.extend(self.advice)
            if not self.advice:
                lines.append(
                    "remedy: a shorter speed.validity.hold_time (the drift is rate_max x "
                    "hold_time), or more table points (schedule.points)"
                )
        if none:
            lines.append(
                "remedy: no configuration change is checked here; a law for unknown speed "
                "needs a speed estimate from the rotor's motion, which this tool does not "
                "generate"
            )
        if not lines[0].startswith("speed validity"):
            lines[0] = "speed validity: " + lines[0]
        return tuple(lines)


def constant(ms: ModeSchedule, k: int) -> ModeSchedule:
    """``ms`` with its set ``k`` in force at every table speed."""
    law = describe(ms.mode)
    n = ms.speeds.size
    blocks: dict[str, Any] = {
        str(b.block): np.repeat(getattr(ms, str(b.block))[k : k + 1], n, 0) for b in law.blocks
    }
    return replace(ms, ok=np.repeat(ms.ok[k : k + 1], n, 0), **blocks)


def _loops(
    cfg: Config, ms: ModeSchedule, grid: Array, at: NDArray[np.intp], gains: dict[str, Array]
) -> Loops:
    """Loops closing the plants at ``grid[at]`` with the per-loop ``gains``."""
    plants = discretize(loop_plant(cfg, ms.name), grid[at], cfg.Ts)
    finite = np.all(
        np.stack([np.isfinite(g.reshape(g.shape[0], -1)).all(axis=1) for g in gains.values()]),
        axis=0,
    )
    return Loops(
        grid=grid,
        rows=at,
        Phi=plants.Phi,
        Gamma=plants.Gamma,
        Gd=plants.Gd,
        C=plants.C,
        gains=gains,
        finite=finite,
        law=configured(cfg, ms.mode),
        Gw=plants.Gw,
    )


def _judge(cfg: Config, loops: Loops) -> tuple[NDArray[np.bool_], Array]:
    """Per loop: misses the margins at some delay, and its largest |z|."""
    v = cfg.verify
    bad = ~loops.finite.copy()
    rho = np.zeros(loops.rows.size)
    for delay in sorted({0, v.delay_periods}):
        z = loop_poles(loops, cfg.Ts, delay)
        decay, damping, _ = pole_metrics(z, cfg.Ts)
        bad |= ((decay < v.decay_rate_min) | (damping < v.damping_min)).any(axis=1)
        rho = np.maximum(rho, np.abs(z).max(axis=1))
    return bad, rho


def _sets(ms: ModeSchedule, index: NDArray[np.intp]) -> dict[str, Array]:
    law = describe(ms.mode)
    return {str(b.block): np.asarray(getattr(ms, str(b.block)))[index] for b in law.blocks}


def screen_points(n: int) -> NDArray[np.intp]:
    """Table indices the screen closes each set at: both ends and every
    :data:`SCREEN_STRIDE`-th point between (the fine-grid verification follows)."""
    return np.unique(np.r_[np.arange(0, n, SCREEN_STRIDE), n - 1]).astype(np.intp)


def screen(cfg: Config, ms: ModeSchedule) -> tuple[tuple[int, ...], Array]:
    """Table sets meeting the margins at the :func:`screen_points` speeds, best first, and
    each set's largest |z| there (shape (N,))."""
    n = ms.speeds.size
    grid = np.asarray(ms.speeds, dtype=np.float64)[screen_points(n)]
    at = np.tile(np.arange(grid.size, dtype=np.intp), n)
    which = np.repeat(np.arange(n, dtype=np.intp), grid.size)
    bad, rho = _judge(cfg, _loops(cfg, ms, grid, at, _sets(ms, which)))
    fails = np.zeros(n, dtype=bool)
    worst = np.zeros(n)
    np.logical_or.at(fails, which, bad)
    np.maximum.at(worst, which, rho)
    order = [int(k) for k in np.argsort(worst, kind="stable") if not fails[k] and ms.ok[k]]
    return tuple(order), worst


@dataclass(frozen=True)
class HoldResult:
    """The hold check of one mode: failing speed bands, the largest |z| of its loops, and
    the smallest drift [rad/s] at which a held set misses its margins (inf: none)."""

    bands: tuple[tuple[float, float], ...]
    worst: float
    fail_drift: float


def hold_check(
    cfg: Config, ms: ModeSchedule, drift: float, extra: Sequence[float] = ()
) -> HoldResult:
    """Every set the scheduler can hold, closed with the fine-grid plants within ``drift`` of
    the speeds where it can be in force (beyond those speeds)."""
    grid = fine_grid(ms.speeds, cfg.verify.grid_factor, tuple(extra))
    sc = Scheduler(ms.speeds, cfg.schedule.method, cfg.schedule.hysteresis)
    none = HoldResult((), 0.0, float("inf"))
    if drift <= 0.0:
        return none
    pairs: list[tuple[int, int]] = []
    dist: list[float] = []
    if sc.method == "nearest":
        rows, index = sc.candidate_sets(grid)
        for k in np.unique(index):
            held = grid[rows[index == k]]
            near = (grid >= held.min() - drift) & (grid <= held.max() + drift)
            near &= (grid < held.min()) | (grid > held.max())
            for m in np.nonzero(near)[0]:
                pairs.append((int(k), int(m)))
                dist.append(float(max(held.min() - grid[m], grid[m] - held.max())))
        if not pairs:
            return none
        sets = _sets(ms, np.array([p[0] for p in pairs], dtype=np.intp))
    else:
        j, t = sc.weights_all(grid)
        for r, w in enumerate(grid):
            near = np.nonzero((np.abs(grid - w) <= drift) & (np.arange(grid.size) != r))[0]
            pairs.extend((r, int(m)) for m in near)
            dist.extend(float(abs(grid[m] - w)) for m in near)
        if not pairs:
            return none
        r_ = np.array([p[0] for p in pairs], dtype=np.intp)
        lo, hi = _sets(ms, j[r_]), _sets(ms, j[r_] + 1)
        tt = t[r_]
        sets = {b: (1.0 - tt).reshape(-1, 1, 1) * lo[b] + tt.reshape(-1, 1, 1) * hi[b] for b in lo}
    at = np.array([p[1] for p in pairs], dtype=np.intp)
    bad, rho = _judge(cfg, _loops(cfg, ms, grid, at, sets))
    fail = np.zeros(grid.size, dtype=bool)
    np.logical_or.at(fail, at, bad)
    d = np.asarray(dist)
    first = float(d[bad].min()) if bad.any() else float("inf")
    return HoldResult(bands(grid, fail), float(rho.max()), first)


def check_mode(cfg: Config, ms: ModeSchedule, critical: Sequence[Critical] = ()) -> ModeFallback:
    """The fallback set of one mode and its hold check (see the module docstring)."""
    order, _ = screen(cfg, ms)
    chosen: int | None = None
    whole: ModeVerification | None = None
    for k in order[:MAX_CANDIDATES]:
        mv = verify_mode(cfg, constant(ms, k), critical)
        if whole is None or mv.passed:
            whole = mv
        if mv.passed:
            chosen = k
            break
    drift = drift_rad_s(cfg)
    h = hold_check(cfg, ms, drift, [c.speed_rad_s for c in critical])
    return ModeFallback(
        ms.name,
        chosen,
        float(ms.speeds[chosen]) if chosen is not None else None,
        whole,
        order,
        h.bands,
        h.worst,
        float(ms.speeds[-1]),
        h.fail_drift,
    )


def drift_rad_s(cfg: Config) -> float:
    """How far the speed can move from the one a held set was computed for: ``rate_max x``
    the hold in whole periods and the scheduler's lag
    (:func:`amb_codegen.law.scheduler.lag_periods`: the set in force when the speed is lost
    was computed from a speed up to that many periods older)."""
    return cfg.speed_validity.rate_max * (hold_periods(cfg) + _lag(cfg)) * cfg.Ts


def _lag(cfg: Config) -> int:
    return lag_periods(cfg.schedule.method, cfg.schedule.update_divider)


def check(
    cfg: Config,
    implemented: dict[str, ModeSchedule],
    critical: dict[str, tuple[Critical, ...]] | None = None,
) -> FallbackCheck:
    """:func:`check_mode` of every mode of ``implemented`` (the gains the tables implement)."""
    crit = critical or {}
    modes = {n: check_mode(cfg, ms, crit.get(n, ())) for n, ms in implemented.items()}
    fb = FallbackCheck(
        modes,
        cfg.speed_validity.hold_time,
        cfg.speed_validity.rate_max,
        drift_rad_s(cfg),
        cfg.speed_max,
    )
    held = [n for n, m in modes.items() if m.hold_bands]
    if held:
        fb = replace(fb, advice=_hold_advice(cfg, implemented, crit, held, modes))
    return fb


def _hold_advice(
    cfg: Config,
    implemented: dict[str, ModeSchedule],
    crit: dict[str, tuple[Critical, ...]],
    held: list[str],
    modes: dict[str, ModeFallback],
) -> tuple[str, ...]:
    """The longest hold time, in whole periods, whose drift stays below the first failing one;
    checked by running the hold check of the failing modes again with it."""
    first = min(modes[n].hold_fail_rad_s for n in held)
    periods = math.ceil(first / (cfg.speed_validity.rate_max * cfg.Ts)) - 1 - _lag(cfg)
    if periods < 0:
        return ()
    hold = round(periods * cfg.Ts, 9)
    short = replace(cfg, speed_validity=replace(cfg.speed_validity, hold_time=hold))
    drift = drift_rad_s(short)
    for n in held:
        h = hold_check(short, implemented[n], drift, [c.speed_rad_s for c in crit.get(n, ())])
        if h.bands:
            return (f"tried and refused: speed.validity.hold_time = {hold:g} (still misses)",)
    return (
        f"remedy (checked: the hold check passes): speed.validity.hold_time = {hold:g} "
        f"(drift {drift:.3g} rad/s; a held set first misses its margins at {first:.3g} "
        f"rad/s)",
    )
