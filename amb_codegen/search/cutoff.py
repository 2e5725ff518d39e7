"""The derivative's cutoff the tool chooses (``law.derivative_cutoff_hz = 0``).

The noise on the references falls with the cutoff of the derivative's low-pass (a
derivative's noise is roughly ``D sigma`` times the filter's bandwidth) while the phase the
filter takes from the loop grows. The choice is the **highest** cutoff at which every mode's
reference noise (:mod:`amb_codegen.verify.noise`, at ``noise.sensor_rms`` and
``noise.current_rms``, on the fine grid, at ``verify.delay_periods``) is at most
``noise.reference_rms_max``: the least phase that meets the target. It is found by bisection
on a log scale to :data:`REL_RESOLUTION` (below the target's cutoff the noise keeps falling
until the filter's lag destabilizes the loop), and then held to what the raw difference's loop
has: the ISO 14839-3 zone of every mode's sensitivity peak on the fine grid
(:func:`amb_codegen.verify.sensitivity.iso_zone`); the margins are the verification's.

The plants do not depend on the cutoff: the fine grid's loops are built once and only the law
is swapped per candidate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from amb_codegen import design
from amb_codegen.config import Config
from amb_codegen.design import Design
from amb_codegen.quantize.filter import with_cutoff
from amb_codegen.verify import sensitivity as sens
from amb_codegen.verify.loops import Loops, at_cutoff, mode_loops
from amb_codegen.verify.noise import loops_noise

#: Lowest cutoff the search considers [Hz]: far below the loop's bandwidth (100 Hz natural
#: frequency), where the filter's lag has long destabilized every mode.
F_LOW_HZ = 10.0
#: Relative resolution of the chosen cutoff: 1 %, far finer than the noise target's meaning.
REL_RESOLUTION = 0.01
#: Steps of REL_RESOLUTION down from the bisection's cutoff (on the table speeds) that the fine
#: grid may ask for; the noise between table speeds is within a few % of theirs.
FINE_STEPS = 10
#: Frequency points of the sensitivity check (with the refinement of
#: :func:`~amb_codegen.verify.sensitivity.sweep`): a third of the report's grid, 4 % apart; a
#: resonance of damping 0.02 or more is 4 % wide at half power, and the refinement finds its
#: top.
ISO_POINTS = 200


@dataclass(frozen=True)
class CutoffChoice:
    """The derivative's cutoff and why.

    ``cutoff_hz`` is the cutoff the law uses (the Nyquist frequency: the raw difference);
    ``chosen`` says the tool chose it; ``worst_ref`` the largest reference rms per mode there
    [A]; ``zones`` the ISO zone per mode there and ``raw_zones`` the raw difference's (only
    when chosen); ``problem`` is non-empty when no cutoff meets the target and the zones.
    """

    cutoff_hz: float
    chosen: bool
    worst_ref: dict[str, float]
    zones: dict[str, str]
    raw_zones: dict[str, str]
    problem: str = ""


class _Candidates:
    """The fine grid's loops of every mode, with the law of any cutoff swapped in."""

    def __init__(self, cfg: Config, des: Design) -> None:
        self.cfg = cfg
        base = with_cutoff(cfg, 0.5 / cfg.Ts)  # any resolved cutoff: the plants are the same
        self.loops = {n: mode_loops(base, ms) for n, ms in des.modes.items()}
        self.table_speeds = {n: ms.speeds for n, ms in des.modes.items()}

    def at(self, f: float) -> dict[str, Loops]:
        return {n: at_cutoff(self.cfg, lo, f) for n, lo in self.loops.items()}

    def worst_reference(self, f: float, coarse: bool = False) -> dict[str, float]:
        """Largest reference rms per mode at cutoff ``f`` (``inf``: unstable somewhere), on
        the fine grid or (``coarse``) at the table speeds."""
        c, out = self.cfg, {}
        for name, lo in self.at(f).items():
            if coarse:
                lo = lo.take(np.isin(lo.speeds, self.table_speeds[name]))
            try:
                n = loops_noise(
                    lo, c.Ts, c.verify.delay_periods, c.noise.sensor_rms, c.noise.current_rms
                )
                out[name] = n.worst_ref if math.isfinite(n.worst_ref) else math.inf
            except ValueError:
                out[name] = math.inf
        return out

    def zones(self, f: float) -> dict[str, str]:
        """The ISO 14839-3 zone of each mode's worst sensitivity peak at cutoff ``f``.

        Closed at the table speeds only (the gain sets the scheduler holds there), a tenth of
        the fine grid's loops: the peak moves smoothly with the speed between them (the report
        sweeps the whole fine grid), and only the zone is compared, whose limits are 33 % apart.
        """
        c, out = self.cfg, {}
        grid = sens.frequency_grid(c.Ts, ISO_POINTS)
        for name, lo in self.at(f).items():
            lo = lo.take(np.isin(lo.speeds, self.table_speeds[name]))
            loop = sens.ImplementedLoop(lo, c.Ts, c.verify.delay_periods)
            peak = sens.sweep(loop, c.Ts, grid).peak[lo.finite]
            top = float(peak.max()) if peak.size else math.inf
            out[name] = sens.iso_zone(top) if math.isfinite(top) else sens.WORST_ZONE
        return out


#: Cutoffs per decade scanned for the least reference noise any cutoff reaches (the refusal's
#: figure): 8 per decade, 33 % apart, on the table speeds.
SCAN_PER_DECADE = 8


def _unreachable(cfg: Config, cand: _Candidates, nyquist: float) -> str:
    """The refusal when no cutoff meets the target: the least worst reference noise any
    stable cutoff of a log scan reaches, and where (or that none is stable)."""
    n = max(2, math.ceil(SCAN_PER_DECADE * math.log10(nyquist / F_LOW_HZ)))
    best: tuple[float, float, dict[str, float]] | None = None
    for f in np.geomspace(F_LOW_HZ, nyquist, n):
        ref = cand.worst_reference(float(f), coarse=True)
        w = max(ref.values())
        if math.isfinite(w) and (best is None or w < best[0]):
            best = (w, float(f), ref)
    nz = cfg.noise
    head = (
        f"no derivative cutoff brings the reference noise to noise.reference_rms_max = "
        f"{nz.reference_rms_max:g} A with a stable loop"
    )
    at = f"at noise.sensor_rms = {nz.sensor_rms:g} m and noise.current_rms = {nz.current_rms:g} A"
    if best is None:
        return (
            f"{head}: at no cutoff from {F_LOW_HZ:g} Hz to the Nyquist frequency is every "
            f"mode's loop stable ({at}); see the verification without the filter "
            "(law.derivative_cutoff_hz at or beyond Nyquist)"
        )
    w, f, ref = best
    return (
        f"{head}: the least any cutoff reaches is {w:.3g} A, at {f:.4g} Hz ("
        + ", ".join(f"{m} {v:.3g} A" for m, v in ref.items())
        + f"; {at}, at the table speeds; the ISO-zone rule and the tolerance corners may "
        "need more)"
    )


def choose(cfg: Config, des: Design) -> CutoffChoice:
    """The cutoff of ``cfg`` if it gives one, else the one the tool chooses (module doc)."""
    fc = cfg.law.derivative_cutoff_hz
    cand = _Candidates(cfg, des)
    if fc != 0.0:
        return CutoffChoice(fc, False, cand.worst_reference(fc), {}, {})
    target = cfg.noise.reference_rms_max
    nyquist = 0.5 / cfg.Ts
    ref = cand.worst_reference(nyquist)
    if not all(math.isfinite(v) for v in ref.values()):
        # the raw difference's loop is unstable somewhere: the verification refuses it (with
        # its cause and remedies); no filter is chosen for a loop that does not stand
        return CutoffChoice(nyquist, True, ref, {}, {})
    raw_zones = cand.zones(nyquist)
    if max(ref.values()) <= target:
        return CutoffChoice(nyquist, True, ref, raw_zones, raw_zones)
    lo, hi = math.log(F_LOW_HZ), math.log(nyquist)
    while hi - lo > math.log1p(REL_RESOLUTION):
        mid = 0.5 * (lo + hi)
        w = max(cand.worst_reference(math.exp(mid), coarse=True).values())
        lo, hi = (mid, hi) if (w <= target or not math.isfinite(w)) else (lo, mid)
    # the bisection closes the table speeds' loops (a tenth of the fine grid's); the fine grid
    # confirms, stepping down by the resolution where a speed between them is noisier
    f = math.floor(math.exp(lo) * 10.0) / 10.0  # 0.1 Hz, rounded down: still meets
    ref = cand.worst_reference(f)
    for _ in range(FINE_STEPS):
        if max(ref.values()) <= target:
            break
        f = math.floor(f * (1.0 - REL_RESOLUTION) * 10.0) / 10.0
        ref = cand.worst_reference(f)
    if not max(ref.values()) <= target:
        return CutoffChoice(f, True, ref, {}, raw_zones, _unreachable(cfg, cand, nyquist))
    zones = cand.zones(f)
    worse = [n for n in zones if zones[n] > raw_zones[n]]
    problem = ""
    if worse:
        problem = (
            f"the derivative cutoff {f:g} Hz that brings the reference noise to "
            f"noise.reference_rms_max = {target:g} A moves "
            + ", ".join(f"{n} from ISO zone {raw_zones[n]} to {zones[n]}" for n in worse)
            + "; set law.derivative_cutoff_hz or relax noise.reference_rms_max"
        )
    return CutoffChoice(f, True, ref, zones, raw_zones, problem)


def resolve(cfg: Config) -> CutoffChoice:
    """:func:`choose` for ``cfg`` and its design."""
    return choose(cfg, design.design(cfg))


def pin(cfg: Config, choice: CutoffChoice) -> Config:
    """``cfg`` with the cutoff its law uses written in: ``choice``'s where ``cfg`` says 0.

    What every stage below the search takes (:func:`amb_codegen.quantize.filter.configured`
    refuses an unresolved cutoff); a rotor perturbed from it (a tolerance corner) keeps the
    firmware's filter instead of having one chosen for it.
    """
    if cfg.law.derivative_cutoff_hz != 0.0:
        return cfg
    return with_cutoff(cfg, choice.cutoff_hz)


def pinned(cfg: Config) -> Config:
    """:func:`pin` of :func:`resolve`: ``cfg`` with its cutoff resolved (designs and searches
    only where ``cfg`` says 0)."""
    if cfg.law.derivative_cutoff_hz != 0.0:
        return cfg
    return pin(cfg, resolve(cfg))
