"""Quantization stage: the one package that turns physical numbers into the C's integers.

All number conversion lives here. It chooses every Q format from proven bounds, rounds the gain
tables and the scheduler's thresholds, and holds the integer primitives (:func:`asr`,
:func:`rshr`, :func:`sat`) that the C helpers in ``amb_fixed.h`` implement and
:mod:`amb_codegen.law.intmodel` reuses.

Signals (raw units of :mod:`amb_codegen.interface`): positions in nm, currents in uA, speed in
mrad/s, all ``int32_t``. A gain ``G`` [A/m] becomes ``round(G * CUR_PER_A / POS_PER_M * 2^q)``
(output counts per input count, ``q`` fraction bits); the derivative table holds ``D / Ts`` so the
C multiplies the plain difference ``y_k - y_{k-1}``. Products and sums are ``int64_t``; each
block's sum is shifted right (rounding) by ``q - F`` into the law's format, uA with ``F``
fraction bits, which is also the integrators' format. The bounds in :class:`Bound` are computed
from the integer tables themselves and every one is checked here: a configuration whose numbers
do not fit is rejected with the bound that fails.

Modules: :mod:`.arith` (integer primitives, limits, unit scales, the transfer's decay),
:mod:`.gains` (Q formats, gain tables, bounds, the stage :func:`quantize` and
:func:`dequantize`), :mod:`.thresholds` (scheduler thresholds), :mod:`.board` (the firmware
shell's numbers), :mod:`.memory` (table layout and the memory budget). Import from
:mod:`amb_codegen.quantize`; the split is an implementation detail.
"""

from __future__ import annotations

from amb_codegen.quantize.arith import (
    ACC_SUM_MAX,
    ACC_TERM_MAX,
    GAIN_PER_A_M,
    INT32_MAX,
    INT32_MIN,
    Q_CAP,
    T_BITS,
    TRANSFER_SHIFT_MAX,
    UINT16_MAX,
    asr,
    decay,
    describe_raw,
    raw_limit,
    round_half_up,
    rshr,
    sat,
    transfer_shift,
)
from amb_codegen.quantize.board import (
    ADC_CODES,
    BAUD_ERROR_MAX,
    LSPCLK_HZ,
    REF_TBPRD_MIN,
    SYSCLK_HZ,
    TBPRD_MAX,
    Affine,
    BoardConsts,
    adc_span,
    affine,
    board,
    board_refs,
    reference_tbprd,
    sample_clocks,
    speed_brr,
    timeout_periods,
)
from amb_codegen.quantize.gains import (
    Array,
    Bound,
    Limits,
    ModeTable,
    QFormat,
    Quantized,
    declared_limits,
    dequantize,
    frac_bits,
    integrator_format,
    quantize,
    range_bounds,
)
from amb_codegen.quantize.memory import TABLE_WORDS_MAX, points_max, table_words
from amb_codegen.quantize.thresholds import SchedTables, omega_phys, sched_tables

__all__ = [
    "ACC_SUM_MAX",
    "ACC_TERM_MAX",
    "ADC_CODES",
    "BAUD_ERROR_MAX",
    "GAIN_PER_A_M",
    "INT32_MAX",
    "INT32_MIN",
    "LSPCLK_HZ",
    "Q_CAP",
    "REF_TBPRD_MIN",
    "SYSCLK_HZ",
    "TABLE_WORDS_MAX",
    "TBPRD_MAX",
    "TRANSFER_SHIFT_MAX",
    "T_BITS",
    "UINT16_MAX",
    "Affine",
    "Array",
    "BoardConsts",
    "Bound",
    "Limits",
    "ModeTable",
    "QFormat",
    "Quantized",
    "SchedTables",
    "adc_span",
    "affine",
    "asr",
    "board",
    "board_refs",
    "decay",
    "declared_limits",
    "dequantize",
    "describe_raw",
    "frac_bits",
    "integrator_format",
    "omega_phys",
    "points_max",
    "quantize",
    "range_bounds",
    "raw_limit",
    "reference_tbprd",
    "round_half_up",
    "rshr",
    "sample_clocks",
    "sat",
    "sched_tables",
    "speed_brr",
    "table_words",
    "timeout_periods",
    "transfer_shift",
]
