"""Checked remedies: each candidate change of a refused configuration designed and verified
(:func:`amb_codegen.pipeline.run` on the changed configuration), and the refusal's details
extended with what passed and what was tried (:func:`advise`).

A floor above the pipeline: the pipeline's run is a pure verdict, and only the commands that
print a refusal (``build``, ``design``, ``report``) pay for the trials, through :func:`run`.
"""

from __future__ import annotations

from dataclasses import replace

from amb_codegen import admit, analysis, pipeline, verify
from amb_codegen.config import Config
from amb_codegen.emit.cost import IsrCost
from amb_codegen.errors import DesignRejected
from amb_codegen.pipeline import STAGES, Rejection, Run
from amb_codegen.quantize import board
from amb_codegen.remedies.changes import (
    MAX_TRIALS,
    Candidate,
    candidates,
    tolerance_candidates,
)
from amb_codegen.verify import period as isr_period
from amb_codegen.verify.tolerance import CornerVerification


def checked_remedies(
    cfg: Config,
    ver: verify.Verification,
    an: analysis.Analysis,
    cands: list[Candidate] | None = None,
) -> tuple[str, ...]:
    """Design and verify the :func:`.changes.candidates` of a refused ``ver``
    (or the ``cands`` given).

    In each group the candidates are tried in order until one passes the verification and the
    tolerance corners, at most :data:`.changes.MAX_TRIALS` in all. Returns the
    lines that say which change passes (the only ones printed as configuration changes) and
    which were tried and refused.
    """
    cands = candidates(cfg, ver, an) if cands is None else cands
    if not cands:
        return ()
    lines: list[str] = []
    tried: dict[str, list[str]] = {}
    passed: set[str] = set()
    n = 0
    for i, c in enumerate(cands):
        if c.group in passed:
            continue
        if n == MAX_TRIALS:
            rest = [x.toml for x in cands[i:] if x.group not in passed]
            lines.append(f"stopped after {n} trials; not tried: {', '.join(rest)}")
            break
        n += 1
        r2 = pipeline.run(c.cfg, until="verification", trial=True)
        v2, cv2 = r2.verification, r2.corners or {}
        if v2 is None:  # refused before its verification (the design itself)
            why = r2.rejections[0].summary if r2.rejections else "refused"
            tried.setdefault(c.group, []).append(f"{c.label}: {why}")
            continue
        if v2.passed and all(m.passed for m in cv2.values()):
            passed.add(c.group)
            lines.append(
                f"remedy (checked: design and verification pass): {c.toml}"
                + (f" ({c.label})" if c.group.startswith("anisotropy") else "")
            )
        else:
            bad = "; ".join(
                [
                    f"{m.mode} at {verify.fmt_bands(m.bands)}, {verify.worst_text(m)}"
                    + (
                        f", damping {m.least_damped.damping:.3f} (min {v2.damping_min:g})"
                        if m.least_damped is not None and m.least_damped.damping < v2.damping_min
                        else ""
                    )
                    for m in v2.modes.values()
                    if not m.passed
                ]
                + [
                    f"{m.mode} at a tolerance corner at {verify.fmt_bands(m.bands)}"
                    for m in cv2.values()
                    if not m.passed and v2.modes[m.mode].passed
                ]
            )
            tried.setdefault(c.group, []).append(f"{c.label}: {bad}")
    for group, fails in tried.items():
        lines.append(f"tried and refused ({group}): " + " | ".join(fails))
    if not passed:
        lines.append("no checked remedy: every configuration change tried is refused too")
    return tuple(lines)


def checked_period(cfg: Config, costs: IsrCost) -> tuple[str, ...]:
    """The least sample time that holds the ISR and the reference PWM's carrier, built and
    checked."""
    carrier = 2 * board.reference_tbprd(cfg.board.reference_pwm_frequency, cfg.source)
    Ts = isr_period.remedy_Ts(costs, carrier)
    change = f"[sampling] Ts = {Ts:.6g}"
    cfg2 = replace(cfg, Ts=Ts)
    if not admit.accepts(cfg2):
        return (f"no checked remedy: {change} is refused by the configuration's rules",)
    r2 = pipeline.run(cfg2)
    if r2.rejections:
        return (f"tried and refused: {change}: {r2.rejections[0].summary}",)
    return (f"remedy (checked: the build passes, the ISR fits its period): {change}",)


def tolerance_advice(r: Run) -> tuple[bool, tuple[str, ...]]:
    """Whether ``r``'s design holds every mode at every tolerance corner, and what to change.

    For a refused design the lines are the refusal's summary and its checked remedies (the
    least anisotropy of the dead bearing, of :data:`.changes.ANISOTROPY_STEPS`,
    whose design passes nominally and at every corner, and the steps tried and refused).
    """
    rej = next((x for x in r.rejections if x.stage in ("verification", "tolerance")), None)
    if rej is None:
        n = sum(m.n_corners for m in (r.corners or {}).values())
        return True, (f"every mode meets its margins at every tolerance corner ({n} points)",)
    keep = ("remedy (checked", "tried and refused", "no checked remedy", "stopped after")
    return False, (rej.summary, *(d for d in rej.details if d.startswith(keep)))


def advise(r: Run) -> Run:
    """``r`` with the checked remedies of each refusal that has them added to its details: a
    failed verification (:func:`checked_remedies`), a fault mode that misses a tolerance
    corner (the dead bearing's least anisotropy that holds them) and an ISR longer than its
    period (:func:`checked_period`)."""
    out: list[Rejection] = []
    for rj in r.rejections:
        more: tuple[str, ...] = ()
        if _spillover_only(r, rj.stage):
            pass  # no change of the rigid design tried here damps a bending mode: the filter does
        elif rj.stage == "verification" and r.verification is not None and r.analysis is not None:
            more = checked_remedies(r.cfg, r.verification, r.analysis)
        elif rj.stage == "tolerance" and r.verification is not None and r.analysis is not None:
            assert r.corners is not None and r.design is not None
            bad = [
                n
                for n, m in r.corners.items()
                if not m.passed and r.design.modes[n].weights is not None
            ]
            cands = tolerance_candidates(r.cfg, bad)
            more = checked_remedies(r.cfg, r.verification, r.analysis, cands)
        elif rj.stage == "costs" and r.costs is not None:
            more = checked_period(r.cfg, r.costs)
        out.append(replace(rj, details=rj.details + more) if more else rj)
    return replace(r, rejections=tuple(out))


def _spillover_only(r: Run, stage: str) -> bool:
    """The refusal of ``stage`` is the bending modes' alone: the rigid margins hold in every
    failing mode (the remedy named is the bending filter, :mod:`amb_codegen.verify.bending`)."""
    modes: list[verify.ModeVerification] | list[CornerVerification] = []
    if stage == "verification" and r.verification is not None:
        modes = list(r.verification.modes.values())
    elif stage == "tolerance" and r.corners is not None:
        modes = list(r.corners.values())
    bad = [m for m in modes if not m.passed]
    return bool(bad) and all(m.rigid_passed for m in bad)


def run(cfg: Config, *, until: str = STAGES[-1], keep_going: bool = False) -> Run:
    """:func:`amb_codegen.pipeline.run`, then :func:`advise`: what a command that prints a
    refusal shows."""
    return advise(pipeline.run(cfg, until=until, keep_going=keep_going))


def build(cfg: Config) -> Run:
    """:func:`run` for a library user: the whole pipeline, a refusal raised with its checked
    remedies (what ``amb-codegen build`` prints).

    Raises
    ------
    DesignRejected
        :func:`amb_codegen.pipeline.build`'s refusals, their details with the checked remedies.
    """
    r = run(cfg)
    if r.rejection is not None:
        raise DesignRejected(r.rejection.text)
    return r
