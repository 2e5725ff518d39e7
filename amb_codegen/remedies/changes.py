"""Concrete configuration changes that may cure a refused verification, to be checked.

:func:`candidates` lists them for the failing modes of a verification, cheapest first;
:mod:`amb_codegen.remedies.checked` designs and verifies each modified configuration and prints
only a change that passes, with the ones it tried.

* Lost reachability in a fault mode that anisotropy of a bearing restores (the analysis's
  remedy trials): that bearing made anisotropic by :data:`ANISOTROPY_STEPS` in turn (the
  least step that restores reachability is not always enough for the verification margins).
* A failure away from every flagged speed: twice the table points, linear interpolation; a
  slower normal design (:data:`SLOWER_STEPS` on ``design.normal.natural_frequency_hz``) when
  the normal mode fails, and faster amplifiers (:data:`FASTER_AMPLIFIER_STEPS` on
  ``amplifier.bandwidth_hz``) when they lag.
* A fault mode that misses its margins at a tolerance corner (:func:`tolerance_candidates`):
  the dead bearing made anisotropic by :data:`ANISOTROPY_STEPS` in turn, so that the first
  step that passes is the least anisotropy (of those steps) that holds the tolerances.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from amb_codegen import admit
from amb_codegen.analysis import Analysis, kx_step
from amb_codegen.config import Config
from amb_codegen.model import MODES
from amb_codegen.verify import Verification

#: Relative anisotropy steps of a bearing's stiffer direction tried in turn.
ANISOTROPY_STEPS: tuple[float, ...] = (0.05, 0.10, 0.15, 0.20, 0.30, 0.40)

#: At most this many modified configurations are designed and verified per refusal (each is a
#: design and a verification of all modes, about a second).
MAX_TRIALS = 6


@dataclass(frozen=True)
class Candidate:
    """One configuration change: its group, the TOML that applies it, and a short label."""

    group: str
    toml: str
    label: str
    cfg: Config


def _kx_toml(kx: tuple[float, float]) -> str:
    return f"[{kx[0]:.1f}, {kx[1]:.1f}]"


def candidates(cfg: Config, ver: Verification, an: Analysis) -> list[Candidate]:
    """The changes to check for the failing modes of ``ver`` (see the module docstring)."""
    out: list[Candidate] = []
    generic = False
    normal = False
    for m in ver.modes.values():
        if m.passed:
            continue
        hits = [
            u
            for u in an.modes[m.mode].unreachable
            if any(lo - 1e-9 <= u.speed_rad_s <= hi + 1e-9 for lo, hi in m.bands)
        ]
        for which in dict.fromkeys(b for u in hits for b in u.remedy_bearings):
            for frac in ANISOTROPY_STEPS:
                c2, _, _ = kx_step(cfg, which, frac)
                kx = (c2.bearing_a if which == "A" else c2.bearing_b).kx
                out.append(
                    Candidate(
                        f"anisotropy_{which}",
                        f"[bearing.{which}] kx = {_kx_toml(kx)}",
                        f"{100 * frac:.0f} %",
                        c2,
                    )
                )
        generic = generic or (not hits and not m.no_lqr)
        normal = normal or (m.mode == "normal" and not hits and not m.no_lqr)
    if generic:
        sc = cfg.schedule
        out.append(
            Candidate(
                "schedule",
                f"[schedule] points = {2 * sc.points}",
                f"points = {2 * sc.points}",
                replace(cfg, schedule=replace(sc, points=2 * sc.points)),
            )
        )
        if sc.method == "nearest":
            out.append(
                Candidate(
                    "schedule",
                    '[schedule] method = "interpolate"',
                    "interpolate",
                    replace(cfg, schedule=replace(sc, method="interpolate")),
                )
            )
        out += _bandwidth_candidates(cfg, normal)
    return [c for c in out if admit.accepts(c.cfg)]


#: Factors on the normal design's natural frequency tried in turn (a loop too fast for its
#: amplifier and sampling), and on the amplifiers' bandwidth (the hardware's side).
SLOWER_STEPS: tuple[float, ...] = (0.5, 0.25)
FASTER_AMPLIFIER_STEPS: tuple[float, ...] = (2.0, 4.0)


def _bandwidth_candidates(cfg: Config, normal: bool) -> list[Candidate]:
    """A slower normal design (when the normal mode fails) and faster amplifiers (when they
    lag: ``amplifier.bandwidth_hz`` > 0)."""
    out: list[Candidate] = []
    if normal:
        nd = cfg.normal_design
        for k in SLOWER_STEPS:
            f = nd.natural_frequency_hz * k
            out.append(
                Candidate(
                    "natural frequency",
                    f"[design.normal] natural_frequency_hz = {f:g}",
                    f"{f:g} Hz",
                    replace(cfg, normal_design=replace(nd, natural_frequency_hz=f)),
                )
            )
    amp = cfg.amplifier
    if amp.bandwidth_hz > 0.0:
        for k in FASTER_AMPLIFIER_STEPS:
            bw = amp.bandwidth_hz * k
            out.append(
                Candidate(
                    "amplifier",
                    f"[amplifier] bandwidth_hz = {bw:g}",
                    f"{bw:g} Hz",
                    replace(cfg, amplifier=replace(amp, bandwidth_hz=bw)),
                )
            )
    return out


def tolerance_candidates(cfg: Config, modes: list[str]) -> list[Candidate]:
    """The dead bearing of each fault mode in ``modes`` made more anisotropic, step by step."""
    out: list[Candidate] = []
    dead = dict.fromkeys(b.name for m in modes for b in MODES[m].dead)
    for which in dead:
        for frac in ANISOTROPY_STEPS:
            c2, _, _ = kx_step(cfg, which, frac)
            kx = (c2.bearing_a if which == "A" else c2.bearing_b).kx
            out.append(
                Candidate(
                    f"anisotropy_{which}",
                    f"[bearing.{which}] kx = {_kx_toml(kx)}",
                    f"+{100 * frac:.0f} %",
                    c2,
                )
            )
    return [c for c in out if admit.accepts(c.cfg)]
