"""Exploration (issue 21): eq. 23 parameters per mode for which the flexible verification of
``tests/data/bending_840.toml`` passes. A research script, not a test and not the product.

Cheap first: the design once (the pipeline up to ``design``: the rigid design, the derivative's
cutoff, the fault modes' tolerance search; cached in ``--cache``), or the eq. 47 design alone
(``--design eq47``, no tolerance search); per operating mode the fine grid's loops on the
flexible plant (every ``--step``-th loop), nominal and at the bending frequency +-10 %
(``tolerance.bending_frequency``). A candidate filter swaps only the law (the plants are
built once); :meth:`Mode.judge` gives the least bending damping (the verification's own
continuity identification, :mod:`amb_codegen.verify.bending`) per variant and delay (0 and
1), and the least damping and slowest decay of every other pole. The score is
``min(bending / verify.bending_damping_min, rigid damping / verify.damping_min, decay /
verify.decay_rate_min)``: >= 1 passes this screen.

Commands (``python bench/bendsearch.py CMD ...``):

- ``check``: the verification itself (a mode far above the bandwidth, the identification);
- ``screen MODE``: a grid over the families low-pass x {identity, lag, lead, notch}
  (``--family soft --corners``: the normal mode's family against the soft-rotor corners);
- ``random MODE N``: N seeded log-uniform candidates over the whole parameter box;
- ``refine MODE "[f_f, D, f_n, D_n, f_d, D_d]"``: a pattern search from a start;
- ``profile MODE "[...]"``: that filter's bending damping at five speeds;
- ``confirm '{"normal": [...]}'``: the whole pipeline up to the verification and the
  tolerance corners (``keep_going``) with those sets, per mode its figures (the judge).
"""

from __future__ import annotations

import argparse
import itertools
import json
import pickle
import time
from collections.abc import Iterator
from dataclasses import fields, replace
from pathlib import Path

import numpy as np

from amb_codegen import admit, design, pipeline
from amb_codegen.config import Config
from amb_codegen.design import ModeSchedule
from amb_codegen.law.bending import BendingParams
from amb_codegen.quantize.filter import configured
from amb_codegen.verify import bending as vb
from amb_codegen.verify.bending import bending_poles
from amb_codegen.verify.corners import _scale_bending, perturb
from amb_codegen.verify.loops import Loops, eigvals, loop_matrices, mode_loops, same_loops_on
from amb_codegen.verify.poles import pole_metrics

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "bending_840.toml"
MODES = ("normal", "fault_A", "fault_B")
#: Eq. 23's six parameters, as the law's filter names them (its prewarping aside).
KEYS = tuple(f.name for f in fields(BendingParams) if f.name != "prewarp_hz")
Params = tuple[float, float, float, float, float, float]
Designed = tuple[Config, dict[str, ModeSchedule], dict[str, tuple[float, ...]]]


def base_config() -> Config:
    """``bending_840.toml`` with the filter enabled (its default parameters)."""
    text = DATA.read_text() + "\n[bending_filter]\nenabled = true\n"
    return admit.parse(text, "bending_840.toml")


def designed(cfg: Config, cache: Path, which: str) -> Designed:
    """The pinned configuration, the schedules (``which``: ``hardened``, the pipeline's; or
    ``eq47``, the design without the fault modes' tolerance search) and the critical speeds."""
    if cache.exists():
        cfg0, sched, crit, base = pickle.loads(cache.read_bytes())
    else:
        r = pipeline.run(cfg, until="design")
        assert r.design is not None and r.critical is not None
        cfg0 = r.pinned
        sched = dict(r.design.modes)
        crit = {n: tuple(c.speed_rad_s for c in cs) for n, cs in r.critical.items()}
        base = dict(design.design(replace(cfg0, bending=())).modes)
        cache.write_bytes(pickle.dumps((cfg0, sched, crit, base)))
    return cfg0, (base if which == "eq47" else sched), crit


def with_filter(cfg: Config, mode: str, p: Params) -> Config:
    """``cfg`` with operating mode ``mode``'s eq. 23 parameters ``p`` (f_f, D, f_n, D_n, f_d,
    D_d), the filter enabled."""
    i = MODES.index(mode)
    bf = cfg.bending_filter
    new: dict[str, object] = {}
    for k, v in zip(KEYS, p, strict=True):
        t = list(getattr(bf, k))
        t[i] = float(v)
        new[k] = tuple(t)
    return replace(cfg, bending_filter=replace(bf, enabled=True, **new))  # type: ignore[arg-type]


class Mode:
    """The fine grid's loops of one operating mode: nominal and at the bending frequency's
    corners (``tolerance.bending_frequency``), the rest of the configuration nominal."""

    def __init__(
        self,
        cfg: Config,
        name: str,
        ms: ModeSchedule,
        extra: tuple[float, ...],
        step: int,
        corners: bool = False,
    ):
        self.cfg, self.name, self.ms = cfg, name, ms
        lp = mode_loops(cfg, ms, extra)
        lp = lp.take(np.arange(0, lp.rows.size, step))
        tol = cfg.tolerance.bending_frequency
        self.variants: list[tuple[str, Config, Loops]] = [("nominal", cfg, lp)]
        for sign, f in (("-", 1.0 - tol), ("+", 1.0 + tol)):
            c = _scale_bending(cfg, f)
            self.variants.append((f"f_b {sign}{tol:.0%}", c, same_loops_on(c, lp, ms)))
        if corners:  # the soft rotor's corners (where the normal mode's rigid margins fail)
            t = cfg.tolerance
            for kia, kib, fb in itertools.product((-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)):
                errors = {"mass": -t.mass, "Ie": -t.Ie, "ki_A": kia * t.ki[0]}
                errors |= {"ki_B": kib * t.ki[1], "kx_A": -t.kx[0], "kx_B": -t.kx[1]}
                c = perturb(cfg, errors | {"bending_frequency": fb * tol})
                label = f"soft ki {kia:+.0f}{kib:+.0f} f_b {fb:+.0f}"
                self.variants.append((label, c, same_loops_on(c, lp, ms, cache=False)))

    def judge(self, p: Params | None) -> dict[str, float]:
        """Least bending damping per (variant, delay); ``bend``, ``rigid_damping`` and
        ``decay`` the worst over all (``p`` None: no filter)."""
        out: dict[str, float] = {}
        worst = [np.inf, np.inf, np.inf]
        for label, c, lp in self.variants:
            if p is None:
                cc = replace(c, bending_filter=replace(c.bending_filter, enabled=False))
            else:
                cc = with_filter(c, self.name, p)
            lpc = replace(lp, law=configured(cc, self.ms.mode))
            fin = lpc.finite
            for delay in (0, 1):
                z = eigvals(loop_matrices(lpc, cc.Ts, delay))
                bp = bending_poles(cc, lpc, delay, z)
                decay, damp, _ = pole_metrics(np.where(bp.mask, 0.5, z), cc.Ts)
                figs = (
                    float(bp.damping[fin].min()),
                    float(np.where(bp.mask, np.inf, damp)[fin].min()),
                    float(np.where(bp.mask, np.inf, decay)[fin].min()),
                )
                out[f"{label} d{delay}"] = figs[0]
                worst = [min(a, b) for a, b in zip(worst, figs, strict=True)]
        out["bend"], out["rigid_damping"], out["decay"] = worst
        return out

    def score(self, p: Params) -> tuple[float, dict[str, float]]:
        """:meth:`judge` and its score (>= 1 passes; ``-inf`` for a filter that does not fit
        the fixed point)."""
        try:
            r = self.judge(p)
        except Exception:  # a filter the quantizer refuses (ConfigError)
            return -np.inf, {}
        v = self.cfg.verify
        s = min(
            r["bend"] / v.bending_damping_min,
            r["rigid_damping"] / v.damping_min,
            r["decay"] / v.decay_rate_min,
        )
        return s, r


def screen_candidates() -> Iterator[Params]:
    """Low-pass (none, 200 ... 2000 Hz) x lead-lag (identity; lag or lead of ratio 1.5, 2.5
    around 500, 840, 1200 Hz; notch at 760, 840, 920 Hz with D_n 0.02, D_d 0.4)."""
    lls: list[tuple[float, float, float, float]] = [(1000.0, 1.0, 1000.0, 1.0)]
    for fc in (500.0, 840.0, 1200.0):
        for r in (1.5, 2.5):
            lls.append((fc * r**0.5, 0.5, fc / r**0.5, 0.5))  # lag around fc
            lls.append((fc / r**0.5, 0.5, fc * r**0.5, 0.5))  # lead around fc
    lls += [(fn, 0.02, fn, 0.4) for fn in (760.0, 840.0, 920.0)]
    for ff in (0.0, 200.0, 300.0, 400.0, 500.0, 600.0, 800.0, 1200.0, 2000.0):
        for D in (0.5,) if ff == 0.0 else (0.1, 0.3, 0.7):
            for ll in lls:
                yield (ff, D, *ll)


def soft_candidates() -> Iterator[Params]:
    """The normal mode's family against the soft-rotor corners (``--corners``): low-pass 350,
    500, 650 Hz, D 0.4, 0.7, times the identity or a lag of ratio 1.5, 2.5 around 700, 900 Hz
    (D_n = D_d = 0.7)."""
    for ff, D in itertools.product((350.0, 500.0, 650.0), (0.4, 0.7)):
        yield (ff, D, 1000.0, 1.0, 1000.0, 1.0)
        for fc, r in itertools.product((700.0, 900.0), (1.5, 2.5)):
            yield (ff, D, fc * r**0.5, 0.7, fc / r**0.5, 0.7)


def random_candidates(n: int, seed: int = 21) -> Iterator[Params]:
    """``n`` seeded candidates, log-uniform: f_f none (30 %) or 300 ... 4000 Hz, f_n and f_d
    300 ... 3000 Hz, D and D_d 0.05 ... 1.5, D_n 0.01 ... 1.5."""
    rng = np.random.default_rng(seed)

    def lu(a: float, b: float) -> float:
        return float(np.exp(rng.uniform(np.log(a), np.log(b))))

    for _ in range(n):
        ff = 0.0 if rng.random() < 0.3 else lu(300.0, 4000.0)
        yield (
            ff,
            lu(0.05, 1.5),
            lu(300.0, 3000.0),
            lu(0.01, 1.5),
            lu(300.0, 3000.0),
            lu(0.05, 1.5),
        )


def refine(m: Mode, p: Params, factor: float = 1.25) -> tuple[float, Params, dict[str, float]]:
    """Pattern search on the score: each parameter times ``factor`` or its inverse, the factor
    halved (in log) when nothing improves, down to 2 %."""
    best, r = m.score(p)
    q = list(p)
    while factor > 1.02:
        improved = False
        for i in range(6):
            for f in (factor, 1.0 / factor):
                if q[i] == 0.0:
                    continue
                t = list(q)
                t[i] = min(t[i] * f, 2.0) if i % 2 else t[i] * f
                s, rt = m.score((t[0], t[1], t[2], t[3], t[4], t[5]))
                if s > best:
                    best, r, q, improved = s, rt, t, True
                    show(s, q, r)
        if not improved:
            factor = factor**0.5
    return best, (q[0], q[1], q[2], q[3], q[4], q[5]), r


def profile(
    m: Mode, p: Params, speeds: tuple[float, ...] = (0.0, 262.0, 524.0, 785.0, 1047.0)
) -> None:
    """The bending damping of ``p`` at ``speeds`` (the nearest loop), per variant and delay."""
    for label, c, lp in m.variants:
        cc = with_filter(c, m.name, p)
        lpc = replace(lp, law=configured(cc, m.ms.mode))
        for delay in (0, 1):
            z = eigvals(loop_matrices(lpc, cc.Ts, delay))
            d = bending_poles(cc, lpc, delay, z).damping[:, 0]
            at = [int(np.argmin(np.abs(lpc.speeds - v))) for v in speeds]
            row = " ".join(f"{lpc.speeds[i]:.0f}: {d[i]:.4f}" for i in at)
            print(f"{label} delay {delay}: {row}", flush=True)


def check(cfg: Config, sched: dict[str, ModeSchedule], crit: dict[str, tuple[float, ...]]) -> None:
    """The verification's own check: the mode of ``cfg`` at 840, 2500 and 4000 Hz without a
    filter, per mode and delay its least damping and how often nearest-first continuity and
    modal participation disagree (every 4th loop of the fine grid)."""
    off = replace(cfg, bending_filter=replace(cfg.bending_filter, enabled=False))
    for f_hz in (840.0, 2500.0, 4000.0):
        c = replace(off, bending=(replace(off.bending[0], frequency_hz=f_hz),))
        for name in MODES:
            ms = sched[name]
            lp = mode_loops(c, ms, crit.get(name, ()))
            lp = replace(lp, law=configured(c, ms.mode)).take(np.arange(0, lp.rows.size, 4))
            for delay in (0, 1):
                A = loop_matrices(lp, c.Ts, delay)
                z = eigvals(A)
                col, ambiguous = vb._assign(vb.reference_poles(c, lp), z)
                part = vb._participation(c, A, z)
                differ = ~np.all(np.sort(col, axis=1) == np.sort(part, axis=1), axis=1)
                d = np.where(lp.finite, bending_poles(c, lp, delay, z).damping[:, 0], np.inf)
                print(
                    f"{f_hz:5.0f} Hz {name:8s} delay {delay}: least damping {d.min():+.4f}; "
                    f"ambiguous {ambiguous.sum()} of {ambiguous.size} loops; continuity and "
                    f"participation differ at {(differ & ~ambiguous).sum()} unambiguous ones",
                    flush=True,
                )


def show(s: float, p: Params | list[float], r: dict[str, float]) -> None:
    """One candidate's line."""
    print(f"{s:8.3f}", [round(x, 3) for x in p], {k: round(v, 4) for k, v in r.items()}, flush=True)


def confirm(sets: dict[str, Params]) -> None:
    """The pipeline up to the verification and the corners with ``sets`` (the others the
    defaults): per mode the verdicts, the rigid margins and the noise."""
    cfg = base_config()
    for name, p in sets.items():
        cfg = with_filter(cfg, name, p)
    t = time.process_time()
    r = pipeline.run(cfg, until="verification", keep_going=True)
    print(f"pipeline to the verification and the corners: {time.process_time() - t:.0f} s CPU")
    assert r.verification is not None and r.cutoff is not None
    print(f"derivative cutoff {r.cutoff.cutoff_hz:g} Hz, zones {r.cutoff.zones}")
    for n, mv in r.verification.modes.items():
        w, ld = mv.worst, mv.least_damped
        assert w is not None and ld is not None
        print(
            f"{n}: passed {mv.passed} (rigid {mv.rigid_passed}); worst |z| {w.abs_z:.7f} (decay "
            f"{w.decay_rate:.2f} 1/s at {w.speed_rad_s:.1f} rad/s); least damping {ld.damping:.4f} "
            f"at {ld.speed_rad_s:.1f} rad/s, delay {ld.delay}, {ld.freq_rad_s / (2 * np.pi):.0f} Hz"
        )
        for b in mv.bending:
            print("   ", b.text)
        if r.noise is not None and r.noise_lsb is not None:
            print(
                f"    noise: reference {r.noise[n].worst_ref:.3f} A rms, rotor "
                f"{r.noise[n].worst_pos * 1e6:.2f} um; +-1 ADC step "
                f"{r.noise_lsb[n].worst_ref:.3f} A"
            )
    for n, c in (r.corners or {}).items():
        s, ld = c.slowest, c.least_damped
        assert s is not None and ld is not None
        print(
            f"{n} corners: passed {c.passed} (rigid {c.rigid_passed}); slowest decay "
            f"{s.decay_rate:.2f} 1/s; least damping {ld.damping:.4f} ({c.least_corner})"
        )
        for b in c.bending:
            print("   ", b.text)
    for j in r.rejections:
        print("refused:", j.stage, j.summary)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cmd", choices=("screen", "random", "refine", "profile", "check", "confirm"))
    ap.add_argument("args", nargs="*")
    ap.add_argument("--design", choices=("hardened", "eq47"), default="hardened")
    ap.add_argument("--step", type=int, default=8, help="every step-th loop of the fine grid")
    ap.add_argument("--corners", action="store_true", help="also 8 soft-rotor corners")
    ap.add_argument("--family", choices=("broad", "soft"), default="broad", help="screen's")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/bendsearch_design.pkl"))
    a = ap.parse_args()
    if a.cmd == "confirm":
        confirm({k: tuple(v) for k, v in json.loads(a.args[0]).items()})
        return
    t = time.process_time()
    cfg0, sched, crit = designed(base_config(), a.cache, a.design)
    if a.cmd == "check":
        check(cfg0, sched, crit)
        return
    name = a.args[0]
    m = Mode(cfg0, name, sched[name], crit.get(name, ()), a.step, a.corners)
    ident: Params = (0.0, 0.5, 1000.0, 1.0, 1000.0, 1.0)  # the identity: no filter's figures
    s0, r0 = m.score(ident)
    show(s0, ident, r0)
    if a.cmd in ("refine", "profile"):
        p = json.loads(a.args[1])
        start: Params = (p[0], p[1], p[2], p[3], p[4], p[5])
        if a.cmd == "profile":
            profile(m, start)
            return
        best = refine(m, start)
        print("best:", end=" ")
        show(*best)
    else:
        if a.cmd == "random":
            cands = random_candidates(int(a.args[1]))
        else:
            cands = soft_candidates() if a.family == "soft" else screen_candidates()
        res = []
        for p in cands:
            s, r = m.score(p)
            res.append((s, p, r))
        res.sort(key=lambda x: -x[0])
        print("best 5:")
        for s, p, r in res[:5]:
            show(s, p, r)
    print(f"{time.process_time() - t:.0f} s CPU")


if __name__ == "__main__":
    main()
