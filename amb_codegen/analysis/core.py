"""The analysis itself: :func:`analyze` scans every mode and describes every rank drop."""

from __future__ import annotations

import numpy as np

from amb_codegen.analysis.pbh import (
    Band,
    PbhProblem,
    Scan,
    ScanPoint,
    Spectrum,
    pbh_margin,
    pbh_problem,
    refine_minimum,
    scan_grid,
    state_scales,
)
from amb_codegen.analysis.physics import (
    NODE_RTOL,
    cause_text,
    closed_form_check,
    mode_node,
    remedy_text,
    remedy_trials,
    standstill_conditions,
)
from amb_codegen.analysis.results import (
    GRID_POINTS,
    RANK_TOL,
    Analysis,
    ClosedForm,
    ModeAnalysis,
    RemedyTrial,
    Unreachable,
)
from amb_codegen.config import Config
from amb_codegen.model import MODE_NAMES, MODES

#: Remedy trials (three re-scans each) are run for at most this many unreachable entries of a
#: mode; later entries refer to them.
MAX_TRIAL_ENTRIES = 4


def _unreachable(
    cfg: Config,
    mode: str,
    prob: PbhProblem,
    drop: ScanPoint | Band,
    L: float,
    cf: ClosedForm | None,
    earlier: Unreachable | None,
) -> Unreachable:
    """Describe one drop; ``earlier`` (an entry with trials) saves re-running the trials."""
    working = MODES[mode].working
    if isinstance(drop, Band):
        p, start, until = drop.worst, drop.lo, drop.hi
    else:
        p, start, until = drop, drop.speed, None
    # every eigenvalue that is unreachable at this speed (a conjugate pair, or +-lambda at rest)
    sv, mu = prob.exact_all(p.speed)
    lost = mu[sv < RANK_TOL] * prob.w0 if np.any(sv < RANK_TOL) else np.array([p.lam])
    stabilizable = bool(np.all(lost.real < -1e-9 * np.maximum(np.abs(lost), 1.0)))
    # report the member with Im >= 0 and the largest real part (the unstable one, if any)
    lam = complex(max(lost, key=lambda z: (z.imag >= -1e-12 * max(abs(z), 1.0), z.real)))
    p = ScanPoint(p.speed, p.margin, lam)
    node = mode_node(cfg, mode, p) if mode != "normal" else None
    wpos = {"A": cfg.bearing_a.position, "B": cfg.bearing_b.position}
    at_working = (
        node is not None
        and len(working) == 1
        and abs(node - wpos[working]) <= NODE_RTOL * max(L, 1e-12)
    )
    if mode == "normal":
        trials: tuple[RemedyTrial, ...] = ()
        bearings: tuple[str, ...] = ()
        remedy = remedy_text(cfg, mode, trials, bearings, cf)
    elif earlier is None:
        trials = remedy_trials(cfg, mode, start, p.speed if until is None else until)
        bearings = tuple(t.change[-1] for t in trials if t.change[:5] == "aniso" and t.restores)
        remedy = remedy_text(cfg, mode, trials, bearings, cf)
    else:
        trials, bearings = (), earlier.remedy_bearings
        remedy = f"As at {earlier.speed_rad_s:.2f} rad/s: {earlier.remedy}"
    applies = cf is not None and cf.applies
    return Unreachable(
        speed_rad_s=start,
        mode_rad_s=abs(lam.imag),
        node_position_m=node,
        cause=cause_text(cfg, mode, p, node, at_working, start, until),
        remedy=remedy,
        eq29_speed_rad_s=cf.eq29_speed_rad_s if cf is not None and applies else None,
        eq34_mode_rad_s=cf.eq34_mode_rad_s if cf is not None and applies else None,
        margin=p.margin,
        eigenvalue=lam,
        node_at_working_bearing=at_working,
        stabilizable=stabilizable,
        remedy_bearings=bearings,
        trials=trials,
        until_rad_s=until,
    )


# ---------------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------------
def analyze(
    cfg: Config,
    *,
    modes: tuple[str, ...] = MODE_NAMES,
    grid_points: int = GRID_POINTS,
) -> Analysis:
    """Reachability and observability of every mode over [0, speed.max].

    Parameters
    ----------
    cfg : Config
        The validated configuration.
    modes : tuple of str, optional
        The modes to analyse (default: all three, in firmware order).
    grid_points : int, optional
        Points of the speed scan over [0, speed.max], both ends included.

    Returns
    -------
    Analysis
        One :class:`ModeAnalysis` per requested mode (``normal``, ``fault_A``, ``fault_B``).
    """
    for mode in modes:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}")
    L, w0 = state_scales(cfg)
    speeds = scan_grid(0.0, cfg.speed_max, max(grid_points, 2))
    spectrum: Spectrum | None = None
    obs_cache: dict[bytes, Scan] = {}
    result: dict[str, ModeAnalysis] = {}
    for mode in modes:
        spec = MODES[mode]
        reach = pbh_problem(cfg, mode, "reach", L, w0)
        obs = pbh_problem(cfg, mode, "obs", L, w0)
        if spectrum is None:  # A(Omega) and its scaling are the same in every mode
            spectrum = Spectrum(reach.As0, reach.As1, speeds)
        rscan = refine_minimum(reach, spectrum)
        key = obs.X.tobytes()
        if key not in obs_cache:  # C is the same in every mode (all four sensors)
            obs_cache[key] = refine_minimum(obs, spectrum)
        oscan = obs_cache[key]
        cf = closed_form_check(cfg, mode)
        entries: list[Unreachable] = []
        for k, drop in enumerate(rscan.drops()):
            # beyond MAX_TRIAL_ENTRIES, refer to the last entry with trials (the nearest below)
            earlier = entries[MAX_TRIAL_ENTRIES - 1] if k >= MAX_TRIAL_ENTRIES else None
            entries.append(_unreachable(cfg, mode, reach, drop, L, cf, earlier))
        unreachable = tuple(entries)
        r0, _ = reach.exact(0.0)
        o0, _ = obs.exact(0.0)
        result[mode] = ModeAnalysis(
            mode=mode,
            working_bearing=spec.working,
            dead_bearing=None if mode == "normal" else ("A" if spec.working == "B" else "B"),
            unreachable=unreachable,
            observable=not oscan.drops(),
            min_reachability=pbh_margin(rscan.minimum()),
            min_observability=pbh_margin(oscan.minimum()),
            unobservable_speeds_rad_s=tuple(
                d.speed if isinstance(d, ScanPoint) else d.lo for d in oscan.drops()
            ),
            standstill=standstill_conditions(cfg, mode, r0, o0),
            closed_form=cf,
        )
    return Analysis(
        modes=result,
        speed_max_rad_s=cfg.speed_max,
        source=cfg.source,
        length_scale_m=L,
        frequency_scale_rad_s=w0,
        grid_points=speeds.size,
    )
