"""Wiring of the stages: config -> analysis -> design -> verification (-> C, see ``build``).

Pure functions only; the CLI calls these and writes files.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import analysis, design, verify
from .config import Config


@dataclass(frozen=True)
class DesignRun:
    """Artifacts of the design half of the pipeline."""

    cfg: Config
    analysis: analysis.Analysis
    design: design.Design
    verification: verify.Verification


def critical_speeds(an: analysis.Analysis) -> dict[str, tuple[verify.Critical, ...]]:
    """The speeds where the analysis found reachability lost, with cause and remedy."""
    out: dict[str, tuple[verify.Critical, ...]] = {}
    for name, ma in an.modes.items():
        out[name] = tuple(
            verify.Critical(
                speed_rad_s=u.speed_rad_s,
                mode_rad_s=u.mode_rad_s,
                explanation=(
                    f"cause: reachability is lost at {u.speed_rad_s:.2f} rad/s (a mode at "
                    f"{u.mode_rad_s:.2f} rad/s): {u.cause}; remedy: {u.remedy}"
                ),
            )
            for u in ma.unreachable
        )
    return out


def run_design(cfg: Config) -> DesignRun:
    """Analyze, design and verify ``cfg``; never raises on a rejected design."""
    an = analysis.analyze(cfg)
    des = design.design(cfg)
    ver = verify.verify(cfg, des, critical_speeds(an))
    return DesignRun(cfg=cfg, analysis=an, design=des, verification=ver)
