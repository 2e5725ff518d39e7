"""The design's sections of the schema: the gain tables and the scheduler, the fault and normal
modes' LQR, the margins of the verified loop and the box of parameter tolerances.
"""

from __future__ import annotations

from amb_codegen.config.checks import choice, integer, number, vector
from amb_codegen.config.keys import NONNEGATIVE, POSITIVE, Key, Section
from amb_codegen.config.sections import (
    FaultDesign,
    NormalDesign,
    ScheduleConfig,
    ToleranceConfig,
    VerifyConfig,
)

__all__ = ["DESIGN", "GRID_FACTOR_MAX"]

#: Largest fine-grid factor of the verification: its loops' arrays grow linearly with it (the
#: default's build at 100 peaks at about 5 GB and 1.5 min; at 1000 it runs out of memory).
GRID_FACTOR_MAX = 100
#: A relative parameter error: at most half the value, so that every corner stays physical.
_TOL = number(lambda x: 0.0 <= x < 0.5, "in [0, 0.5)")
_TOL2 = vector(2, lambda x: 0.0 <= x < 0.5, "in [0, 0.5)")


#: The design's sections: the gain tables, the LQR weights, the margins and the tolerance box;
#: in the file's order.
DESIGN: dict[str, Section] = {
    "schedule": Section(
        "schedule",
        ScheduleConfig,
        "the gain tables and the scheduler",
        {
            "points": Key(
                integer(2, 4096),
                "",
                "speeds per gain table, evenly spaced over 0 ... speed.max",
                32,
            ),
            "method": Key(
                choice("nearest", "interpolate"),
                "",
                "nearest table speed (with hysteresis) or linear interpolation",
                "nearest",
            ),
            "hysteresis": Key(
                number(lambda x: 0.0 <= x < 0.5, "in [0, 0.5)"),
                "",
                "nearest: half-width of the hold band around each midpoint, fraction of the "
                "grid spacing",
                0.25,
            ),
            "update_divider": Key(
                integer(1, 1000), "periods", "the scheduler refreshes the gains every N periods", 10
            ),
        },
    ),
    "design.fault": Section(
        "fault_design",
        FaultDesign,
        "LQR of the underactuated fault modes, paper eqs. 37-44 and 47",
        {
            "q": Key(
                vector(10, lambda x: x >= 0.0, ">= 0", sized=False),
                "",
                "Q diagonal: beta, x_s, alpha, y_s, their rates, z_I1, z_I2 (paper eq. 47)",
                [1000.0] * 4 + [1.0] * 4 + [0.001] * 2,
            ),
            "r": Key(
                vector(2, lambda x: x > 0.0, "> 0"),
                "",
                "R diagonal: the working bearing's i_x, i_y",
                [0.1, 0.1],
            ),
            "radius": Key(
                number(lambda x: 0.0 < x <= 1.0, "in (0, 1]"),
                "",
                "r of eqs. 41-42: closed-loop poles inside |z| < r",
                0.9998,
            ),
            "integral_weight_factor": Key(
                vector(2, lambda x: x > 0.0, "> 0"),
                "",
                "per fault mode (fault_A, fault_B): factor on q's z_I weights (1 is eq. 47); "
                "faster integrators hold a static radial load closer to the centre (fault_B: "
                "3e4 holds 1 N at 115 um instead of 202 um) at the price of reference noise",
                [1.0, 1.0],
            ),
        },
    ),
    "design.normal": Section(
        "normal_design",
        NormalDesign,
        "per-axis LQR on the decoupled plant M x'' = v (paper Sec. III)",
        {
            "natural_frequency_hz": Key(
                POSITIVE, "Hz", "rigid-body closed-loop natural frequency per axis", 100.0
            ),
            "integral_frequency_hz": Key(NONNEGATIVE, "Hz", "corner of the integral action", 2.0),
            "c_att": Key(
                number(lambda x: 0.0 <= x <= 1.0, "in [0, 1]"),
                "",
                "gyroscopic compensation factor C_att (2014 paper, eq. 6)",
                0.9,
            ),
        },
    ),
    "verify": Section(
        "verify",
        VerifyConfig,
        "margins the implemented closed loop must meet on the fine speed grid",
        {
            "grid_factor": Key(
                integer(10, GRID_FACTOR_MAX),
                "",
                "fine-grid points per table interval (memory and time grow with it: about 5 GB "
                "and 1.5 min at 100)",
                10,
            ),
            "decay_rate_min": Key(
                NONNEGATIVE, "1/s", "slowest admissible closed-loop decay rate -ln|z|/Ts", 1.0
            ),
            "damping_min": Key(
                number(lambda x: 0.0 <= x < 1.0, "in [0, 1)"),
                "",
                "least admissible damping ratio of an oscillatory pole",
                0.02,
            ),
            "delay_periods": Key(
                integer(0, 1),
                "periods",
                "computation delay of the firmware: references act this many periods after the "
                "sample (0 is always checked too)",
                1,
            ),
            "bending_damping_min": Key(
                number(lambda x: 0.0 <= x < 1.0, "in [0, 1)"),
                "",
                "least admissible closed-loop damping ratio of every bending mode's poles "
                "([[bending]]), at every speed, delay and tolerance corner",
                0.005,
            ),
        },
    ),
    "tolerance": Section(
        "tolerance",
        ToleranceConfig,
        "relative parameter errors: the loop is verified, and the fault modes designed, at "
        "every corner of this box",
        {
            "mass": Key(_TOL, "", "relative error of rotor.mass", 0.1),
            "Ie": Key(_TOL, "", "relative error of rotor.Ie", 0.1),
            "Ip": Key(
                _TOL,
                "",
                "relative error of rotor.Ip (0 by default: measure it, e.g. from the nutation "
                "frequency; every nonzero tolerance doubles the corners)",
                0.0,
            ),
            "ki": Key(_TOL2, "", "relative error of bearing.A.ki, bearing.B.ki", [0.1, 0.1]),
            "kx": Key(
                _TOL2,
                "",
                "relative error of bearing.A.kx, bearing.B.kx (both directions of a bearing "
                "alike: its anisotropy ratio is kept)",
                [0.2, 0.2],
            ),
            "bending_frequency": Key(
                _TOL,
                "",
                "relative error of every bending.frequency_hz (all modes alike; unused without "
                "[[bending]])",
                0.1,
            ),
        },
    ),
}
