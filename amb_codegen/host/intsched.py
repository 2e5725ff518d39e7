"""The integer model's gain scheduler: ``amb_sched_t`` and ``amb_sched_update`` of
``templates/amb_scheduler.c.j2``, with the index search of the ``nearest`` and the grid position
of the ``interpolate`` scheduler.

Every ``update_divider`` periods, and at once at a mode switch or a valid speed again, the speed
is sampled; a set that is a table row (``nearest``, a mode without affine entries) is in force
at once, every other is filled over the following
:func:`~amb_codegen.law.scheduler.fill_periods` periods and swapped in whole in the last. More
than the hold's periods without a valid speed put the mode's fallback set in force
(``amb_sched_validity``).
"""

from __future__ import annotations

from collections.abc import Sequence

from amb_codegen.fixed import T_BITS, rshr
from amb_codegen.host.intinputs import int32
from amb_codegen.interface import FLAG_MASK
from amb_codegen.law.scheduler import fill_periods, split
from amb_codegen.quantize import ModeTable
from amb_codegen.quantize.thresholds import SchedTables

__all__ = ["IntScheduler", "grid_position", "nearest_index", "select_index"]

#: ``amb_sched_t.stage``: the nearest index is due (AMB_SCHED_NEAR), a new set is due
#: (AMB_SCHED_NEW).
_NEAR, _NEW = 0x1, 0x2


def select_index(sc: SchedTables, idx: int, w: int, first: bool) -> int:
    """``nearest``: the table index after an update at clamped speed ``w`` [mrad/s].

    ``idx`` is held while ``w`` is in its band
    (:meth:`amb_codegen.law.scheduler.Scheduler.hold`); otherwise, and at the first update
    after ``amb_init``, the nearest index (:func:`nearest_index`).
    """
    if not first and sc.hold_lo[idx] <= w <= sc.hold_hi[idx]:
        return idx
    return nearest_index(sc, w)


def nearest_index(sc: SchedTables, w: int) -> int:
    """``nearest``: the number of ``mid`` entries below ``w`` [mrad/s], as the C finds it: the
    grid position rounded (:func:`grid_position`'s ``x``), then one comparison with the
    midpoint on either side (the rounded position is off by one at most, within a few LSB of
    a midpoint)."""
    x = int32(sc.position(w))
    j = min(rshr(x, T_BITS), sc.points - 1)
    if j > 0 and w <= sc.mid[j - 1]:
        return j - 1
    return j + 1 if w > sc.mid[j] else j


def grid_position(sc: SchedTables, w: int) -> tuple[int, int]:
    """``interpolate``: lower index ``j`` and weight ``t`` (Q :data:`T_BITS`) at speed ``w``
    (:meth:`SchedTables.grid_position`, the position's one owner, stored in an int32)."""
    int32(sc.position(w))
    return sc.grid_position(w)


class IntScheduler:
    """State and per-period update of the scheduler, in integers (``amb_sched_init``).

    Parameters
    ----------
    sc : SchedTables
        The scheduler's tables and method.
    divider : int
        ``update_divider``: periods between samples of the speed.
    normal : ModeTable
        NORMAL's table: its fallback set is in force from ``amb_init`` until a valid speed.

    Attributes
    ----------
    tick : int
        Periods since the last sample, modulo the divider.
    idx : int
        ``nearest``: the table index of the last sample.
    j, t : int
        ``interpolate``: the last sample's lower index and weight.
    shadow : list of int
        The gain set in force (the shadow of the law's layout: no zeros or constants).
    pos : int or None
        Periods of the fill of a computed set so far (None: no fill).
    fill_at : tuple of 2 int
        The grid position of the set being filled.
    stage : int
        ``nearest`` with the index found after the sample: what is due.
    w_sample : int
        The sample's speed [mrad/s].
    stale : int
        Periods without a valid speed, saturating at hold + 1 (and that from ``amb_init``
        until the first valid speed): the fallback set is in force above hold.
    """

    def __init__(self, sc: SchedTables, divider: int, normal: ModeTable) -> None:
        self.sc = sc
        self.divider = divider
        self.tick = 0
        self.idx = 0
        self.j = 0
        self.t = 0
        self.pos: int | None = None
        self.fill_at: tuple[int, int] = (0, 0)
        self.stage = 0
        self.w_sample = 0
        self.stale = sc.hold_periods + 1
        self.shadow: list[int] = self.fallback_set(normal)
        self._expanded: tuple[ModeTable, list[int], tuple[int, ...]] | None = None

    def fallback_set(self, table: ModeTable) -> list[int]:
        """``amb_sched_fallback_set``: the mode's fallback set (its table row, or for a mode with
        affine entries the set ``amb_sched_init`` computed at that index)."""
        return table.storage.gain_set(self.sc.fallback_index(table.code))

    @property
    def fallback(self) -> bool:
        """The fallback set is in force (more than the hold's periods without a valid speed)."""
        return self.stale > self.sc.hold_periods

    def gains(self, table: ModeTable) -> Sequence[int]:
        """The full set of the law's layout: the shadow with the zeros and constants.

        Kept while the shadow is the same list (every update assigns a new one; none is
        changed in place) for the same table: the law asks for it every period."""
        kept = self._expanded
        if kept is not None and kept[0] is table and kept[1] is self.shadow:
            return kept[2]
        full = tuple(table.storage.expand(self.shadow))
        self._expanded = (table, self.shadow, full)
        return full

    def validity(self, speed_ok: int) -> tuple[bool, int]:
        """``amb_sched_validity``: count the periods without a valid speed (the fallback in
        force above the hold); returns whether the scheduler selects from scratch now (a valid
        speed after the fallback, or after none since ``amb_init``), and the flags."""
        hold = self.sc.hold_periods
        if speed_ok:
            resync = self.fallback
            self.stale = 0
            return resync, 0
        self.stale = self.stale + 1 if self.stale <= hold else self.stale
        F = FLAG_MASK
        return False, F["SPEED_INVALID"] | (F["SPEED_FALLBACK"] if self.fallback else 0)

    def update(self, w: int, table: ModeTable | None, changed: bool, speed_ok: int = 1) -> int:
        """``amb_sched_update``: every ``update_divider`` periods, and at once at a mode switch
        or a valid speed again, the speed is sampled; a set that is a table row (``nearest``, a
        mode without affine entries) is in force at once, every other is filled over the
        following :func:`~amb_codegen.law.scheduler.fill_periods` periods and swapped in whole
        in the last (the fallback set in force meanwhile after a switch or a valid speed
        again).

        Parameters
        ----------
        w : int
            The clamped speed [mrad/s].
        table : ModeTable or None
            The table of the mode in force after this period's detection (None: OFF).
        changed : bool
            The mode changes in this period.
        speed_ok : int
            ``amb_input_t.speed_ok``.

        Returns
        -------
        int
            The speed flags.
        """
        sc = self.sc
        div = self.divider
        if split(sc.method, div):
            return self._update_split(w, table, changed, speed_ok)
        was_fallback = self.fallback
        resync, flags = self.validity(speed_ok)
        whole = changed or resync
        refresh = whole
        sampled = False
        if whole:
            self.tick = 0
        if self.tick == 0 and speed_ok:
            if sc.method == "interpolate":
                self.j, self.t = grid_position(sc, w)
                refresh = True
            else:
                held = self.idx
                self.idx = select_index(sc, held, w, resync)
                refresh = refresh or self.idx != held
            sampled = True
        self.tick = 0 if self.tick + 1 >= div else self.tick + 1
        if table is not None:  # a law mode: not OFF (the C's bounds check)
            if self.fallback:
                if changed or not was_fallback:
                    self.shadow = self.fallback_set(table)
                    self.pos = None
            else:
                if refresh:
                    self._begin(table, whole)
                if div == 1 or not (refresh or sampled):
                    self._chunk(table)
        return flags

    def _update_split(self, w: int, table: ModeTable | None, changed: bool, speed_ok: int) -> int:
        """``amb_sched_update`` of the ``nearest`` scheduler with ``update_divider >= 3``: the
        sample tests the hysteresis band and keeps the speed; the next period finds the
        nearest index if it left the band (``amb_sched_resolve``) and puts the new set in
        force or begins its fill; a mode switch or a valid speed again puts the row at the
        held index (a mode without affine entries, the speed sampled now or last inside its
        band) or the fallback set in force at once."""
        sc = self.sc
        div = self.divider
        was_fallback = self.fallback
        resync, flags = self.validity(speed_ok)
        whole = changed or resync
        sampled = False
        if whole:
            self.tick = 0
        if self.tick == 0 and speed_ok:
            held = self.idx
            leave = resync or not sc.hold_lo[held] <= w <= sc.hold_hi[held]
            self.w_sample = w
            self.stage = (_NEAR if leave else 0) | (_NEW if whole else 0) | (self.stage & _NEW)
            sampled = True
        elif whole:
            self.stage |= _NEW
        self.tick = 0 if self.tick + 1 >= div else self.tick + 1
        if table is not None:  # a law mode: not OFF (the C's bounds check)
            st = table.storage
            if self.fallback:
                if changed or not was_fallback:
                    self.shadow = self.fallback_set(table)
                    self.pos = None
            elif whole:
                # the row at the held index if the speed sampled now (or last) is in its band
                row = not self.stage & _NEAR and not st.affine and st.n_table
                self.shadow = st.gain_set(self.idx) if row else self.fallback_set(table)
                self.pos = None
            elif sampled:
                pass  # a sample: its index follows in the next period
            elif self.stage:
                if self.stage & _NEAR:
                    self.idx = nearest_index(sc, self.w_sample)
                self.stage = 0
                self._begin(table, False)  # the same set again when the index is kept
            else:
                self._chunk(table)
        return flags

    def _begin(self, table: ModeTable, whole: bool) -> None:
        """``amb_sched_begin``: the table row in force at once (``nearest``, no affine
        entries), or the fill of the set at the sample begins (the fallback set in force
        until it completes when ``whole``)."""
        st = table.storage
        if self.sc.method != "interpolate" and not st.affine and st.n_table:
            self.shadow = st.gain_set(self.idx)
            self.pos = None
            return
        self.fill_at = (self.j, self.t) if self.sc.method == "interpolate" else (self.idx, 0)
        if whole:
            self.shadow = self.fallback_set(table)
        self.pos = 0

    def _chunk(self, table: ModeTable) -> None:
        """``amb_sched_chunk``: one period of the fill; the set swapped in whole in its
        :func:`~amb_codegen.law.scheduler.fill_periods`-th period."""
        st = table.storage
        periods = fill_periods(st.n_table, len(st.affine), self.divider, self.sc.method)
        if self.pos is not None and self.pos < periods:
            self.pos += 1
            if self.pos >= periods:
                self.shadow = st.gain_set(*self.fill_at)
                self.pos = None
