"""A closed-loop pole's figures (decay rate, damping ratio and frequency of ``s = ln z / Ts``)
and the speed bands where a loop fails."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]


#: |z| below this is a deadbeat pole (the delay and difference states): infinite decay rate.
DEADBEAT = 1e-9
#: |Im s| [rad/s] below which a continuous-equivalent pole counts as real (not oscillatory):
#: far below any rotor mode, above the round-off of log(z)/Ts for real z.
REAL_POLE = 1e-3


def alternating(z: CArray, Ts: float) -> NDArray[np.bool_]:
    """Poles on or near the negative real axis: the state flips sign every period.

    ``ln z / Ts`` puts ``z < 0`` at the Nyquist frequency ``pi / Ts``, but ``z^k = (-1)^k
    (-z)^k`` is no oscillation of the rotor. A pole counts as alternating when its angle from
    the negative real axis, the turn of the envelope ``-z`` per period, is at most its decay
    ``-ln|z|`` per period (the envelope is damped by at least 1/sqrt(2), above any damping
    margin) or within :data:`REAL_POLE` of the axis (``z`` real up to round-off).
    """
    mag = np.abs(z)
    turn = np.pi - np.abs(np.angle(z))
    decay = -np.log(np.maximum(mag, DEADBEAT))
    return np.asarray(
        (mag >= DEADBEAT) & (z.real < 0.0) & (turn <= np.maximum(decay, REAL_POLE * Ts))
    )


def pole_metrics(z: CArray, Ts: float) -> tuple[Array, Array, Array]:
    """Decay rate ``-ln|z|/Ts`` [1/s], damping ratio and frequency |Im s| of ``s = ln z / Ts``.

    Deadbeat poles (|z| < :data:`DEADBEAT`) decay infinitely fast; real poles, positive or
    negative (:func:`alternating`), are not oscillatory: frequency 0, damping 1.
    """
    mag = np.abs(z)
    dead = mag < DEADBEAT
    s = np.log(np.where(dead, 1.0, z)) / Ts
    decay = np.where(dead, np.inf, -s.real)
    real = dead | alternating(z, Ts) | (np.abs(s.imag) < REAL_POLE)
    freq = np.where(real, 0.0, np.abs(s.imag))
    damping = np.where(real, 1.0, -s.real / np.maximum(np.abs(s), np.finfo(float).tiny))
    return decay, damping, freq


def bands(speeds: Array, bad: NDArray[np.bool_]) -> tuple[tuple[float, float], ...]:
    """Maximal runs of ``bad`` over the sorted ``speeds``, as ``(first, last)`` speeds."""
    out: list[tuple[float, float]] = []
    start: float | None = None
    end = 0.0
    for w, b in zip(speeds, bad, strict=True):
        if b and start is None:
            start = float(w)
        if b:
            end = float(w)
        if not b and start is not None:
            out.append((start, end))
            start = None
    if start is not None:
        out.append((start, end))
    return tuple(out)


def fmt_bands(bs: tuple[tuple[float, float], ...]) -> str:
    """``"611.4-631.7 rad/s, ..."`` (a single speed as one number)."""
    return ", ".join(f"{lo:.1f}-{hi:.1f} rad/s" if hi > lo else f"{lo:.1f} rad/s" for lo, hi in bs)
