"""The integer model's inputs: the C's ``int32_t`` stores and ``amb_step``'s input clamping.

:func:`int32` is every store of the integer model (:mod:`amb_codegen.host.intmodel`) into an
``int32_t``: the value must fit, as the quantizer's bounds prove, so a bound it failed to prove
shows up as an ``OverflowError`` in the tests instead of silently wrapping.
:func:`clamp_inputs` clamps the raw inputs to their declared ranges and raises the range flags,
as the first lines of ``amb_step`` (``templates/amb_controller.c.j2``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from amb_codegen.fixed import INT32_MAX, INT32_MIN
from amb_codegen.interface import FLAG_MASK
from amb_codegen.quantize.limits import Limits

__all__ = ["Inputs", "clamp_inputs", "int32"]


def int32(x: int) -> int:
    """``x`` stored in an int32_t: it must fit (proven by the quantizer's bounds).

    Raises
    ------
    OverflowError
        ``x`` is outside the int32 range.
    """
    if not INT32_MIN <= x <= INT32_MAX:
        raise OverflowError(f"int32 store overflows: {x}")
    return x


@dataclass(frozen=True)
class Inputs:
    """One period's raw inputs clamped to their declared ranges.

    Attributes
    ----------
    y : tuple of 4 int
        Positions [nm], within ``+-pos_max``.
    cur : tuple of 4 int
        Coil currents [uA], within ``+-cur_max``.
    omega : int
        Speed [mrad/s], within ``[0, omega_max]``.
    flags : int
        ``SENSOR_RANGE``, ``CURRENT_RANGE``, ``SPEED_RANGE`` where an input was clamped.
    """

    y: tuple[int, int, int, int]
    cur: tuple[int, int, int, int]
    omega: int
    flags: int


def clamp_inputs(lim: Limits, pos: Sequence[int], cur: Sequence[int], omega: int) -> Inputs:
    """``amb_step``'s input clamps on raw inputs (pos [nm], cur [uA], omega [mrad/s]).

    Parameters
    ----------
    lim : Limits
        The declared ranges in raw counts.
    pos, cur : sequences of 4 int
    omega : int

    Returns
    -------
    Inputs
    """
    F = FLAG_MASK
    flags = 0
    y = [0, 0, 0, 0]
    c = [0, 0, 0, 0]
    for k in range(4):
        v = pos[k]
        if v > lim.pos_max:
            v, flags = lim.pos_max, flags | F["SENSOR_RANGE"]
        elif v < -lim.pos_max:
            v, flags = -lim.pos_max, flags | F["SENSOR_RANGE"]
        y[k] = v
        v = cur[k]
        if v > lim.cur_max:
            v, flags = lim.cur_max, flags | F["CURRENT_RANGE"]
        elif v < -lim.cur_max:
            v, flags = -lim.cur_max, flags | F["CURRENT_RANGE"]
        c[k] = v
    w = omega
    if w < 0:
        w, flags = 0, flags | F["SPEED_RANGE"]
    elif w > lim.omega_max:
        w, flags = lim.omega_max, flags | F["SPEED_RANGE"]
    return Inputs((y[0], y[1], y[2], y[3]), (c[0], c[1], c[2], c[3]), w, flags)
