"""Reports of the analysis: the ``analyze --json`` document and the human-readable text."""

from __future__ import annotations

from typing import Any

from amb_codegen.analysis.results import Analysis, Margin, Unreachable


def _sig(x: float, digits: int = 3) -> float:
    return float(f"{x:.{digits}g}")


def _r(x: float | None, nd: int) -> float | None:
    return None if x is None else round(x, nd)


def _margin_json(m: Margin) -> dict[str, Any]:
    return {
        "value": _sig(m.value),
        "speed_rad_s": round(m.speed_rad_s, 2),
        "mode_rad_s": round(m.mode_rad_s, 2),
    }


def to_json(an: Analysis) -> dict[str, Any]:
    """The ``analyze --json`` document (README, ``analyze``), with extra keys.

    Parameters
    ----------
    an : Analysis
        Result of :func:`analyze`.

    Returns
    -------
    dict
        ``{"modes": {mode: {"working_bearing", "unreachable": [{"speed_rad_s",
        "mode_rad_s", ...}], ...}}, ...}``; speeds and frequencies rounded to 0.01 rad/s.
    """
    modes: dict[str, Any] = {}
    for name, ma in an.modes.items():
        st = ma.standstill
        entry: dict[str, Any] = {
            "working_bearing": ma.working_bearing,
            "unreachable": [
                {
                    "speed_rad_s": round(u.speed_rad_s, 2),
                    "mode_rad_s": round(u.mode_rad_s, 2),
                    "until_rad_s": _r(u.until_rad_s, 2),
                    "eigenvalue": [round(u.eigenvalue.real, 4), round(u.eigenvalue.imag, 4)],
                    "margin": _sig(u.margin),
                    "node_position_m": _r(u.node_position_m, 6),
                    "node_at_working_bearing": u.node_at_working_bearing,
                    "stabilizable": u.stabilizable,
                    "eq29_speed_rad_s": _r(u.eq29_speed_rad_s, 2),
                    "eq34_mode_rad_s": _r(u.eq34_mode_rad_s, 2),
                    "cause": u.cause,
                    "remedy": u.remedy,
                    "remedy_bearings": list(u.remedy_bearings),
                    "trials": [
                        {
                            "change": t.change,
                            "restores": t.restores,
                            "margin": _margin_json(t.margin),
                        }
                        for t in u.trials
                    ],
                }
                for u in ma.unreachable
            ],
            "reachable": ma.reachable,
            "observable": ma.observable,
            "unobservable_speeds_rad_s": [round(s, 2) for s in ma.unobservable_speeds_rad_s],
            "min_reachability": _margin_json(ma.min_reachability),
            "min_observability": _margin_json(ma.min_observability),
            "standstill": {
                "a_equals_b": st.a_equals_b,
                "node_condition": st.node_condition,
                "dead_position_m": st.dead_position_m,
                "node_condition_position_m": _r(st.node_condition_position_m, 6),
                "c_equals_d": st.c_equals_d,
                "reachable": st.reachable,
                "observable": st.observable,
                "reach_margin": _sig(st.reach_margin),
                "obs_margin": _sig(st.obs_margin),
            },
        }
        if ma.dead_bearing is not None:
            entry["dead_bearing"] = ma.dead_bearing
        cf = ma.closed_form
        if cf is not None:
            entry["closed_form"] = {
                "applies": cf.applies,
                "working_between": cf.working_between,
                "eq29_speed_rad_s": _r(cf.eq29_speed_rad_s, 2),
                "eq29_in_range": cf.eq29_in_range,
                "eq34_mode_rad_s": _r(cf.eq34_mode_rad_s, 2),
                "eq34_eigenvalue": None
                if cf.eq34_eigenvalue is None
                else [round(cf.eq34_eigenvalue.real, 4), round(cf.eq34_eigenvalue.imag, 4)],
            }
        modes[name] = entry
    return {
        "modes": modes,
        "speed_max_rad_s": an.speed_max_rad_s,
        "tolerance": an.tolerance,
        "grid_points": an.grid_points,
        "config": an.source,
    }


_TITLES = {
    "normal": "normal (both bearings)",
    "fault_A": "fault_A (actuator A dead, bearing B alone)",
    "fault_B": "fault_B (actuator B dead, bearing A alone)",
}


def to_text(an: Analysis) -> str:
    """Human-readable report of :func:`analyze`.

    Parameters
    ----------
    an : Analysis
        Result of :func:`analyze`.

    Returns
    -------
    str
        Per mode: reachability and observability over [0, speed.max], every speed of lost
        reachability with its mode frequency, the eq. 29 / eq. 34 cross-check, the standstill
        conditions of eq. 20, the physical cause and the remedy. Ends with a newline.
    """
    lines = [
        f"Reachability / observability over 0 ... {an.speed_max_rad_s:.1f} rad/s "
        f"({an.source}; PBH margin, scaled, rank drop below {an.tolerance:g})",
    ]
    for name, ma in an.modes.items():
        lines.append("")
        lines.append(f"{_TITLES.get(name, name)}:")
        mr = ma.min_reachability
        if ma.reachable:
            lines.append(
                f"  reachable over the whole range (smallest margin {mr.value:.2g} at "
                f"{mr.speed_rad_s:.2f} rad/s, mode {mr.mode_rad_s:.2f} rad/s)"
            )
        else:
            speeds = ", ".join(_span(u) for u in ma.unreachable)
            lines.append(f"  NOT reachable at {speeds} rad/s")
        mo = ma.min_observability
        if ma.observable:
            lines.append(
                f"  observable over the whole range (smallest margin {mo.value:.2g} at "
                f"{mo.speed_rad_s:.2f} rad/s)"
            )
        else:
            speeds = ", ".join(f"{s:.2f}" for s in ma.unobservable_speeds_rad_s)
            lines.append(f"  NOT observable at {speeds} rad/s")
        for u in ma.unreachable:
            lines.append(
                f"  - {_span(u)} rad/s: unreachable mode lambda = "
                f"{u.eigenvalue.real:.3g} {u.eigenvalue.imag:+.2f}j 1/s, |Im| = "
                f"{u.mode_rad_s:.2f} rad/s (margin {u.margin:.2g})"
                + ("" if u.stabilizable else ", not stabilizable")
            )
            cf = ma.closed_form
            if cf is not None and cf.applies:
                e29 = (
                    "imaginary"
                    if cf.eq29_speed_rad_s is None
                    else (f"{cf.eq29_speed_rad_s:.2f} rad/s")
                )
                lam34 = cf.eq34_eigenvalue or 0j
                if lam34.imag > 0.0:
                    e34 = f"mode {lam34.imag:.2f} rad/s (numeric {u.mode_rad_s:.2f})"
                else:
                    e34 = f"lambda = +-{lam34.real:.2f} 1/s (numeric {abs(u.eigenvalue):.2f})"
                lines.append(
                    f"    cross-check: eq. 29 speed {e29} (numeric {u.speed_rad_s:.2f}), "
                    f"eq. 34 {e34}"
                )
            if u.node_position_m is not None:
                lines.append(f"    node of the mode shape at z = {1e3 * u.node_position_m:.2f} mm")
            lines.append(f"    cause: {u.cause}")
            lines.append(f"    remedy: {u.remedy}")
        cf = ma.closed_form
        if cf is not None and ma.reachable:
            if not cf.applies:
                lines.append(
                    f"  eq. 29 / 34 do not apply: the dead bearing {ma.dead_bearing} is "
                    f"anisotropic, which breaks the circular whirl of eq. 35"
                )
            elif cf.eq29_speed_rad_s is None:
                lines.append(
                    f"  eq. 29 is imaginary (the working bearing {ma.working_bearing} does not "
                    f"lie between the COG and the dead bearing {ma.dead_bearing}): agrees"
                )
            elif not cf.eq29_in_range:
                lines.append(
                    f"  eq. 29 gives {cf.eq29_speed_rad_s:.2f} rad/s, above speed.max: agrees"
                )
        st = ma.standstill
        if st.node_condition is not None:
            w, d = ("b", "a") if name == "fault_A" else ("a", "b")
            rhs = st.node_condition_position_m
            rhs_s = "-" if rhs is None else f"{1e3 * rhs:.2f} mm"
            dead_s = "-" if st.dead_position_m is None else f"{1e3 * st.dead_position_m:.2f} mm"
            lines.append(
                f"  standstill (eq. 20): a = b {_yn(st.a_equals_b)}; {d} = -Ie/({w} m) "
                f"{_yn(st.node_condition)} ({d} = {dead_s}, -Ie/({w} m) = {rhs_s}); "
                f"c = d {_yn(st.c_equals_d)}"
            )
        else:
            lines.append(
                f"  standstill (eq. 20): a = b {_yn(st.a_equals_b)}; c = d {_yn(st.c_equals_d)}"
            )
        lines.append(
            f"    -> at rest {'reachable' if st.reachable else 'NOT reachable'} "
            f"(margin {st.reach_margin:.2g}) and "
            f"{'observable' if st.observable else 'NOT observable'} "
            f"(margin {st.obs_margin:.2g})"
        )
    lines += ["", verdict(an)]
    return "\n".join(lines) + "\n"


def verdict(an: Analysis) -> str:
    """The last line of :func:`to_text`: are all modes reachable and observable everywhere?

    ``analyze`` reports and exits 0 either way; ``design`` and ``build`` verify the loop and
    reject (exit 1) a mode that misses its margins.
    """
    bad = [
        f"{name} NOT reachable at {', '.join(_span(u) for u in ma.unreachable)} rad/s"
        for name, ma in an.modes.items()
        if not ma.reachable
    ] + [
        f"{name} NOT observable at "
        + ", ".join(f"{s:.2f}" for s in ma.unobservable_speeds_rad_s)
        + " rad/s"
        for name, ma in an.modes.items()
        if not ma.observable
    ]
    if not bad:
        return "verdict: every mode reachable and observable over the whole speed range"
    return (
        "verdict: "
        + "; ".join(bad)
        + " (cause and remedy above; design and build reject a mode that misses its margins)"
    )


def _span(u: Unreachable) -> str:
    if u.until_rad_s is None:
        return f"{u.speed_rad_s:.2f}"
    return f"{u.speed_rad_s:.2f} ... {u.until_rad_s:.2f}"


def _yn(flag: bool | None) -> str:
    return "holds" if flag else "does not hold"
