"""Design stage: LQR-derived PID gain schedules for every mode, in sensor coordinates.

The stage lives in :mod:`.schedules`; this package hands its names on.
"""

from __future__ import annotations

from amb_codegen.design.schedules import (
    FAULT_MODES,
    Design,
    LqrWeights,
    ModeSchedule,
    axis_inertias,
    design,
    design_fault_mode,
    design_normal_mode,
    extend_with_integrators,
    fault_weights,
    normal_axis_gains,
    sensor_gains,
    table_speeds,
    to_json,
    to_text,
    weights_text,
)

__all__ = [
    "FAULT_MODES",
    "Design",
    "LqrWeights",
    "ModeSchedule",
    "axis_inertias",
    "design",
    "design_fault_mode",
    "design_normal_mode",
    "extend_with_integrators",
    "fault_weights",
    "normal_axis_gains",
    "sensor_gains",
    "table_speeds",
    "to_json",
    "to_text",
    "weights_text",
]
