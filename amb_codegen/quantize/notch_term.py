"""The generalized notch as the C runs it: a series term of every mode's law in integers
(:class:`IntNotch`), attached to the quantized laws (:func:`attach`).

:mod:`amb_codegen.quantize.notch` owns the notch's formats and its period (:func:`~.notch.step`);
this term puts that period in ``amb_step`` in front of every other series term (the bending
filter) and every additive one, as :func:`amb_codegen.law.notch.with_notch` composes it in the
verified loop. Per period it reads the clamped positions, the clamped speed, ``speed_ok`` and
the gain ``T`` of the mode in force at the period's start (NORMAL's while OFF) at the
scheduler's table index of the last sample (``amb_st.sched.idx``, before this period's update:
the index the gains' scheduler holds, hysteresis included), and that mode's choice of input per
channel (the measured position or the law's input:
:func:`amb_codegen.law.notch.reads_position`); the law, the lift-off and the trips read its
output. The state is one set of four output channels for every mode and the gain acts before
the integration: a table change or a fault switch changes how the notch moves on, not its
output (bumpless). A saturation raises ``AMB_FLAG_SENSOR_RANGE``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from amb_codegen.config import Config
from amb_codegen.errors import DesignRejected
from amb_codegen.fixed import ACC_SUM_MAX, INT32_MAX, T_BITS
from amb_codegen.law.notch import Notch, interpolates
from amb_codegen.law.term import BoundContext, BoundSpec, StateVar, Term
from amb_codegen.quantize.gains import Quantized
from amb_codegen.quantize.notch import (
    C_MAX,
    FADE_SHIFT,
    FRAC,
    INV6,
    INV12,
    INV20,
    INV30,
    ONE,
    QD,
    R_MAX,
    THETA_SHIFT,
    V_MAX,
    NotchFormat,
    NotchState,
    Q,
    Rows,
    notch_format,
    quantize_gain,
    step,
    table_q,
)
from amb_codegen.quantize.thresholds import SchedTables

if TYPE_CHECKING:
    from amb_codegen.law.description import ModeLaw

CArray = NDArray[np.complex128]

#: Entries of one table row ``amb_nf_t[mode][idx]``: per output row ``i`` its ``Re T`` (4), then
#: its ``Im T`` (4); :data:`STRIDE` per output row.
ROW = 32
STRIDE = 8


@dataclass(frozen=True, eq=False)
class IntNotch(Term):
    """The notch in integers (see the module docstring): its constants ``fmt`` and every law
    mode's gains ``re``, ``im`` (by mode code: (R, 4, 4) in Q ``fmt.q_t``): a zero row, then
    the table points from ``skip + 1`` on (the scheduler's grid), and the channels reading the
    measured position ``reads_y`` (by mode code). Compared by identity (it holds arrays)."""

    fmt: NotchFormat | None = None
    #: the scheduler in integers: its method, and the grid position of the speed
    sched: SchedTables | None = None
    re: tuple[NDArray[np.int64], ...] = ()
    im: tuple[NDArray[np.int64], ...] = ()
    reads_y: tuple[tuple[int, ...], ...] = ()
    #: table points below the first one the notch can use (``T = 0`` there in every mode):
    #: the table's row of index ``idx`` is ``max(idx - skip, 0)``, its row 0 all zeros
    skip: int = 0

    kind: ClassVar[str] = "notch"
    fragment: ClassVar[str] = "_term_notch.j2"
    series: ClassVar[bool] = True
    update: ClassVar[str] = Notch.update
    state: ClassVar[tuple[StateVar, ...]] = (
        *(
            StateVar(v.name, v.count, f"{v.doc} [nm, AMB_NF_FRAC fraction bits]")
            for v in Notch.state
        ),
        StateVar("nf_w", 1, "the notch's fade weight of the last period [AMB_NF_Q]"),
    )

    def __post_init__(self) -> None:
        # the gains as nested lists, once (the integer model reads one row a period)
        rows = [
            [(r.tolist(), i.tolist()) for r, i in zip(re, im, strict=True)]
            for re, im in zip(self.re, self.im, strict=True)
        ]
        object.__setattr__(self, "_rows", rows)

    @property
    def f(self) -> NotchFormat:
        """The constants (set by :func:`attach`)."""
        assert self.fmt is not None
        return self.fmt

    def n_states(self, law: ModeLaw) -> int:
        return 16

    def table(self, code: int) -> int:
        """The table row of mode ``code`` (NORMAL's for OFF)."""
        return code if code < len(self.re) else 0

    def int_filter(
        self,
        state: dict[str, list[int]],
        sig: dict[str, list[int]],
        first: bool,
        mode: int = 0,
        omega: int = 0,
        speed_ok: int = 1,
        idx: int = 0,
    ) -> bool:
        """``sig["y"]`` in place by the notch's output ``e`` (the C's ``amb_notch``) at the
        clamped speed ``omega`` with the gain of ``mode`` at the table index ``idx`` or, with
        the interpolating scheduler, linear in ``omega`` between the two table points around
        it (its grid position, the C's ``amb_sched_grid``)."""
        st = NotchState(state["nf_re"], state["nf_im"], state["nf_re1"], state["nf_im1"])
        st.w = state["nf_w"][0]
        m = self.table(mode)
        table = self._rows[m]  # type: ignore[attr-defined]
        upper: Rows | None = None
        t = 0
        if self.sched is not None and self.interpolates:
            idx, t = self.sched.grid_position(omega)
            upper = table[self.row(idx + 1)]
        t_re, t_im = table[self.row(idx)]
        e, moved = step(
            self.f, st, sig["y"], omega, t_re, t_im, self.reads_y[m], speed_ok, upper, t
        )
        for name, v in zip(
            ("nf_re", "nf_im", "nf_re1", "nf_im1"), (st.a, st.b, st.a1, st.b1), strict=True
        ):
            state[name][:] = v
        state["nf_w"][0] = st.w
        sig["y"][:] = e
        return moved

    def row(self, index: int) -> int:
        """The table's row of the table point ``index`` (``max(index - skip, 0)``: the zero row
        below the notch's first point)."""
        return max(index - self.skip, 0)

    @property
    def interpolates(self) -> bool:
        """``T`` linear in the speed between two table points (:func:`interpolates`)."""
        return self.sched is not None and interpolates(self.sched.method)

    def own_bounds(self, law: ModeLaw, c: BoundContext, acc_others: int) -> tuple[BoundSpec, ...]:
        return self.bounds()

    def bounds(self) -> tuple[BoundSpec, ...]:
        """The notch's proven bounds (what, largest value, limit), whatever its inputs."""
        f = self.f
        den = f.theta_min >> 10
        inv = INT32_MAX // max(den, 1)
        big = max(int(np.abs(a).max()) for a in (*self.re, *self.im))
        l1 = max(
            int((np.abs(r) + np.abs(i)).sum(axis=2).max())
            for r, i in zip(self.re, self.im, strict=True)
        )
        theta_max = (f.omega_max * f.k_theta) >> THETA_SHIFT
        d_im = ((theta_max * INV12) >> (2 * Q - QD)) + (inv << (QD - 11))
        span = max(abs(f.fade_lo), abs(f.fade_hi)) + f.omega_max
        return (
            ("theta_min >> 10, the divisor of 1/theta (> 0)", 1, den),
            ("|Im D| (int32)", d_im, INT32_MAX),
            (
                "|D (c - c_k-1)| before its saturation (int64)",
                (1 << (QD - 1)) * 2 * C_MAX + d_im * 2 * C_MAX,
                ACC_SUM_MAX,
            ),
            ("|T| entries (int32)", big, INT32_MAX),
            ("frac bits <= q_t, the shift of T x", FRAC, f.q_t),
            ("|T x| sum of products (int64)", l1 * f.pos_max, ACC_SUM_MAX),
            ("|omega - fade end| 2^-10 inv_fade (int64)", span * f.inv_fade, ACC_SUM_MAX),
            ("|theta| (int32)", theta_max, INT32_MAX),
            ("|e| 2^frac (int32)", f.pos_max << FRAC, INT32_MAX),
            ("|keep c + g v| (int64)", ONE * C_MAX + f.mu * V_MAX, ACC_SUM_MAX),
            *(
                (("|v0 (2^T_BITS - t) + v1 t|, the mix (int64)", V_MAX << T_BITS, ACC_SUM_MAX),)
                if self.interpolates
                else ()
            ),
            ("|w d| 2^-30 + rounding, n (int32)", R_MAX + 1, INT32_MAX),
        )

    def constants(self) -> tuple[tuple[str, str, str], ...]:
        f = self.f
        Ts = f.k_theta / 2.0 ** (Q + THETA_SHIFT) * 1000.0
        return (
            ("AMB_NF_Q", f"{Q}u", "fraction bits of the notch's angle, rotation, fade and gains"),
            ("AMB_NF_Q1", f"{Q + 1}u", "... plus one (the halved term of cos)"),
            ("AMB_NF_ONE", f"INT32_C({ONE})", "1.0 in AMB_NF_Q"),
            ("AMB_NF_FRAC", f"{FRAC}u", "fraction bits of its state [nm]"),
            ("AMB_NF_NM", f"INT32_C({1 << FRAC})", "1 nm in its state"),
            ("AMB_NF_QT", f"{f.q_t}u", "fraction bits of its gains T in amb_nf_t"),
            ("AMB_NF_QD", f"{QD}u", "fraction bits of its output factor D = 1/(1 - e^-j theta)"),
            ("AMB_NF_D_RE", f"INT32_C({1 << (QD - 1)})", "Re D = 0.5 in AMB_NF_QD"),
            ("AMB_NF_D_IM_SHIFT", f"{2 * Q - QD}u", "theta/12 from Q60 into AMB_NF_QD"),
            ("AMB_NF_INV_SCALE", f"INT32_C({1 << (QD - 11)})", "1/theta from Q11 into AMB_NF_QD"),
            ("AMB_NF_THETA_SHIFT", f"{THETA_SHIFT}u", "extra bits of AMB_NF_K_THETA"),
            (
                "AMB_NF_K_THETA",
                f"INT32_C({f.k_theta})",
                f"theta per mrad/s: Ts = {Ts:.9g} s / 1000 in Q{Q + THETA_SHIFT}",
            ),
            (
                "AMB_NF_THETA_MIN",
                f"INT32_C({f.theta_min})",
                f"theta at the fade's start, {f.theta_min / ONE:.9g} rad (1/theta held below)",
            ),
            ("AMB_NF_INV6", f"INT32_C({INV6})", "1/6 in AMB_NF_Q"),
            ("AMB_NF_INV12", f"INT32_C({INV12})", "1/12 in AMB_NF_Q"),
            ("AMB_NF_INV20", f"INT32_C({INV20})", "1/20 in AMB_NF_Q"),
            ("AMB_NF_INV30", f"INT32_C({INV30})", "1/30 in AMB_NF_Q"),
            ("AMB_NF_MU", f"INT32_C({f.mu})", f"mu = epsilon Ts = {f.mu / ONE:.9g} in AMB_NF_Q"),
            ("AMB_NF_MU_HALF", f"INT32_C({f.mu_half})", f"mu / 2 = {f.mu_half / ONE:.9g}"),
            (
                "AMB_NF_FADE_LO",
                f"INT32_C({f.fade_lo})",
                f"fade-in's start, {f.fade_lo / 1000:.9g} rad/s",
            ),
            (
                "AMB_NF_FADE_HI",
                f"INT32_C({f.fade_hi})",
                f"fade-out's end, {f.fade_hi / 1000:.9g} rad/s",
            ),
            (
                "AMB_NF_INV_FADE",
                f"INT32_C({f.inv_fade})",
                f"1 / fade per mrad/s in Q{Q + FADE_SHIFT} "
                f"(fade {2.0 ** (Q + FADE_SHIFT) / f.inv_fade / 1000:.6g} rad/s)",
            ),
            ("AMB_NF_FADE_SHIFT", f"{FADE_SHIFT}u", "extra bits of AMB_NF_INV_FADE"),
            (
                "AMB_NF_W_STEP",
                f"INT32_C({f.w_step})",
                f"largest change of the weight a period, {f.w_step / ONE:.9g}",
            ),
            ("AMB_NF_C_MAX", f"INT32_C({C_MAX})", "saturation of the state's stores"),
            (
                "AMB_NF_SIGN",
                "INT32_C(-1)" if f.objective == "force" else "INT32_C(1)",
                "the notch's output in the law's input e = y + sign n: "
                + (
                    "-1, force rejection"
                    if f.objective == "force"
                    else "+1, displacement rejection"
                ),
            ),
            ("AMB_NF_V_MAX", f"INT32_C({V_MAX})", "saturation of T x [nm 2^AMB_NF_FRAC]"),
            ("AMB_NF_R_MAX", f"INT32_C({R_MAX})", "saturation of Re{D (c - c_k-1)}"),
            (
                "AMB_NF_X_SHIFT",
                f"{f.q_t - FRAC}u",
                "T x from AMB_NF_QT into nm with AMB_NF_FRAC fraction bits",
            ),
            (
                "AMB_NF_SKIP",
                f"INT32_C({self.skip})",
                "table points below the notch's first (T = 0): amb_nf_t's row of index idx is "
                "max(idx - AMB_NF_SKIP, 0), its row 0 zeros",
            ),
            (
                "AMB_NF_ROW",
                f"{ROW}u",
                "entries of one amb_nf_t row: per output Re T (4), then Im T (4)",
            ),
        )

    def table_rows(self, modes: Sequence[tuple[int, str]]) -> list[dict[str, object]]:
        """``amb_nf_t``'s blocks for the law modes ``(code, macro)``: per table point one row
        of :data:`ROW` C literals (``Re T`` row-major, then ``Im T``) with its index."""
        out: list[dict[str, object]] = []
        for n, (code, macro) in enumerate(modes):
            re, im = self.re[code], self.im[code]
            pts = [
                {
                    "index": k,
                    "literals": ", ".join(
                        f"INT32_C({int(v)})" for i in range(4) for v in (*re[k][i], *im[k][i])
                    ),
                    "sep": "," if k + 1 < re.shape[0] else "",
                }
                for k in range(re.shape[0])
            ]
            out.append({"macro": macro, "points": pts, "sep": "," if n + 1 < len(modes) else ""})
        return out

    def position_rows(self, modes: Sequence[tuple[int, str]]) -> list[dict[str, object]]:
        """``amb_nf_pos``'s rows for the law modes ``(code, macro)``: per channel ``1u`` where
        the notch reads the measured position, ``0u`` where the law's input."""
        out: list[dict[str, object]] = []
        for n, (code, macro) in enumerate(modes):
            on = self.reads_y[code]
            out.append(
                {
                    "macro": macro,
                    "literals": ", ".join("1u" if k in on else "0u" for k in range(4)),
                    "sep": "," if n + 1 < len(modes) else "",
                }
            )
        return out

    @property
    def words(self) -> int:
        """The tables' 16-bit words: the gains (int32 entries, two words each), and with a
        channel reading the position ``amb_nf_pos`` (one word per mode and channel)."""
        gains = 2 * sum(int(a.size) + int(b.size) for a, b in zip(self.re, self.im, strict=True))
        return gains + (4 * len(self.re) if any(self.reads_y) else 0)


def attach(
    cfg: Config,
    qz: Quantized,
    tables: Mapping[str, tuple[NDArray[np.float64], CArray, tuple[int, ...]]],
) -> Quantized:
    """``qz`` with the notch in front of every mode's law: ``tables`` by mode name, each the
    table speeds, Herzog's ``T`` (N, 4, 4) and the channels reading the measured position.

    Raises
    ------
    DesignRejected
        A table on another grid than the scheduler's, or a proven bound beyond its limit.
    """
    names = sorted(qz.modes, key=lambda n: qz.modes[n].code)
    for n in names:
        if not np.array_equal(np.asarray(tables[n][0]), np.asarray(qz.speeds)):
            raise DesignRejected(
                f"unbalance_rejection: {n}'s notch table is not on the gains' grid"
            )
    q_t = table_q([tables[n][1] for n in names])
    used = np.flatnonzero(
        np.any([np.abs(tables[n][1]).sum(axis=(1, 2)) > 0 for n in names], axis=0)
    )
    first = int(used[0]) if used.size else len(qz.speeds)
    zero = np.zeros((1, 4, 4), dtype=np.complex128)
    ints = [quantize_gain(np.concatenate([zero, tables[n][1][first:]]), q_t) for n in names]
    fmt = replace(notch_format(cfg, q_t), pos_max=qz.limits.pos_max)  # the clamp's AMB_POS_MAX
    term = IntNotch(
        fmt=fmt,
        sched=qz.sched,
        re=tuple(r for r, _ in ints),
        im=tuple(i for _, i in ints),
        reads_y=tuple(tuple(tables[n][2]) for n in names),
        skip=first - 1,
    )
    for what, v, lim in term.bounds():
        if v > lim:
            raise DesignRejected(f"unbalance_rejection: {what} is {v}, beyond {lim}")
    modes = {
        n: replace(t, law=type(t.law)(t.law.mode, (term, *t.law.terms)))
        for n, t in qz.modes.items()
    }
    return replace(qz, modes=modes)


__all__ = ["ROW", "STRIDE", "IntNotch", "attach"]
