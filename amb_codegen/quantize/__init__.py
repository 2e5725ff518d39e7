"""Quantization stage: the one package that turns physical numbers into the C's integers.

All number conversion lives here. It chooses every Q format from proven bounds, rounds the gain
tables and the scheduler's thresholds, and holds the integer primitives (:func:`asr`,
:func:`rshr`, :func:`sat`) that the C helpers in ``amb_fixed.h`` implement and
:mod:`amb_codegen.host.intmodel` reuses.

Signals (raw units of :mod:`amb_codegen.interface`): positions in nm, currents in uA, speed in
mrad/s, all ``int32_t``. A gain ``G`` [A/m] becomes ``round(G * CUR_PER_A / POS_PER_M * 2^q)``
(output counts per input count, ``q`` fraction bits); the derivative table holds ``D / Ts`` so the
C multiplies the plain difference ``y_k - y_{k-1}``. Products and sums are ``int64_t``; P and D
share one format per mode, and each row's sum of their products is shifted right (rounding) by
``q`` into whole uA and narrowed to int32 once; the rest of the row is int32. The integrator's
step is shifted by ``q - F`` into the integrators' format, uA with ``F`` fraction bits. The
bounds in :class:`Bound` are computed from the integer tables themselves and every one is
checked here: a configuration whose numbers do not fit is rejected with the bound that fails.

The integer primitives, limits, unit scales and the transfer's decay are the C's arithmetic,
one floor below (:mod:`amb_codegen.fixed`), shared with the law's integer model. Modules:
:mod:`.gains` (Q formats, gain tables, the stage :func:`quantize` and :func:`dequantize`),
:mod:`.limits` (raw ranges, the integrators' format, the proven bounds), :mod:`.thresholds`
(scheduler thresholds), :mod:`.board` (the firmware shell's numbers, with the integer
conversions of :mod:`.convert` and the clocks of :mod:`.clocks`), :mod:`.storage` (how
the gain tables are stored: zero, constant, affine or tabulated entries), :mod:`.memory` (the
tables' memory budget). The package exports the stage
(:func:`quantize`, :func:`dequantize` and their results); the primitives, the board's numbers
and the thresholds are imported from the module that owns them.
"""

from __future__ import annotations

from amb_codegen.quantize import (
    board,
    clocks,
    convert,
    gains,
    limits,
    memory,
    storage,
    thresholds,
)
from amb_codegen.quantize.gains import ModeTable, QFormat, Quantized, dequantize, quantize
from amb_codegen.quantize.limits import Bound, Limits
from amb_codegen.quantize.memory import TABLE_WORDS_MAX, points_max, table_words

__all__ = [
    "TABLE_WORDS_MAX",
    "Bound",
    "Limits",
    "ModeTable",
    "QFormat",
    "Quantized",
    "board",
    "clocks",
    "convert",
    "dequantize",
    "gains",
    "limits",
    "memory",
    "points_max",
    "quantize",
    "storage",
    "table_words",
    "thresholds",
]
