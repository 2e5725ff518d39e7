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
  the drift behind the set in force is the lag's share alone, so this check covers it too
  (:mod:`amb_codegen.verify.hold`).

The loops of a chosen set at chosen speeds are :mod:`amb_codegen.verify.set_loops`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.interface import LAW_MODES
from amb_codegen.law.description import describe
from amb_codegen.verify import (
    Critical,
    ModeVerification,
    fmt_bands,
    verify_mode,
    worst_text,
)
from amb_codegen.verify.hold import (
    HoldResult,
    drift_rad_s,
    hold_advice,
    hold_check,
    scheduler_lag,
)
from amb_codegen.verify.set_loops import gain_sets, judge, set_loops

__all__ = [
    "MAX_CANDIDATES",
    "SCREEN_STRIDE",
    "FallbackCheck",
    "HoldResult",
    "ModeFallback",
    "check",
    "check_mode",
    "constant",
    "drift_rad_s",
    "hold_advice",
    "hold_check",
    "scheduler_lag",
    "screen",
    "screen_points",
]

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
    bad, rho = judge(cfg, set_loops(cfg, ms, grid, at, gain_sets(ms, which)))
    fails = np.zeros(n, dtype=bool)
    worst = np.zeros(n)
    np.logical_or.at(fails, which, bad)
    np.maximum.at(worst, which, rho)
    order = [int(k) for k in np.argsort(worst, kind="stable") if not fails[k] and ms.ok[k]]
    return tuple(order), worst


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
        first = min(modes[n].hold_fail_rad_s for n in held)
        fb = replace(fb, advice=hold_advice(cfg, implemented, crit, held, first))
    return fb
