"""The frozen configuration dataclasses: one per TOML section, and :class:`Config` with its digest.

Values only; reading, validating and building them is :mod:`amb_codegen.config.load`.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass

#: The file name reported for the embedded default configuration.
DEFAULT_NAME = "<default>"


@dataclass(frozen=True)
class Rotor:
    """Rigid-rotor inertia data: mass [kg], polar and equatorial moments [kg m^2]."""

    mass: float
    Ip: float
    Ie: float


@dataclass(frozen=True)
class Bearing:
    """One radial actuator: axial position [m], k_i [N/A], k_x per direction (x, y) [N/m]."""

    position: float
    ki: float
    kx: tuple[float, float]


@dataclass(frozen=True)
class SpeedValidity:
    """What the controller does while ``amb_input_t.speed_ok`` is 0.

    ``hold_time`` [s]: the last valid speed is kept this long, then the mode's fallback gain
    set (verified over the whole speed range) is in force; ``rate_max`` [rad/s^2]: the largest
    |dOmega/dt| of the machine, the firmware shell's plausibility limit and the drift the held
    speed is verified against.
    """

    hold_time: float
    rate_max: float


@dataclass(frozen=True)
class ScheduleConfig:
    """Gain-table grid and the scheduler's semantics."""

    points: int
    method: str
    hysteresis: float
    update_divider: int


@dataclass(frozen=True)
class FaultDesign:
    """LQR weights of the fault modes (paper eq. 47): Q, R diagonals and the radius r."""

    q: tuple[float, ...]
    r: tuple[float, float]
    radius: float
    integral_weight_factor: tuple[float, float]


@dataclass(frozen=True)
class NormalDesign:
    """Per-axis LQR of the decoupled normal mode and the gyroscopic factor C_att."""

    natural_frequency_hz: float
    integral_frequency_hz: float
    c_att: float


@dataclass(frozen=True)
class VerifyConfig:
    """Margins the implemented closed loop must meet on the fine speed grid; every bending
    mode's closed-loop poles are held to ``bending_damping_min`` instead of ``damping_min``."""

    grid_factor: int
    decay_rate_min: float
    damping_min: float
    delay_periods: int
    bending_damping_min: float


@dataclass(frozen=True)
class ToleranceConfig:
    """Relative parameter errors the design must hold: each value +- this fraction.

    ``ki`` and ``kx`` per bearing (A, B); a bearing's ``kx`` error scales both its directions,
    so its anisotropy ratio is kept.
    """

    mass: float
    Ie: float
    Ip: float
    ki: tuple[float, float]
    kx: tuple[float, float]
    bending_frequency: float


@dataclass(frozen=True)
class BendingMode:
    """One bending mode of the rotor (an x and a y copy), ``[[bending]]``.

    ``m q'' + 2 zeta m w0 q' + m w0^2 q + g Omega J q' = phi_a^T f`` per direction pair, with
    ``w0 = 2 pi frequency_hz``, ``m = modal_mass``, ``zeta = damping``, ``g = gyroscopic``; the
    shape's values ``actuator`` (planes A, B) and ``sensor`` (planes A, B) are normalised to
    ``modal_mass``.
    """

    frequency_hz: float
    damping: float
    modal_mass: float
    actuator: tuple[float, float]
    sensor: tuple[float, float]
    gyroscopic: float


@dataclass(frozen=True)
class LawConfig:
    """The law's derivative: the cutoff of its per-sensor low-pass [Hz]; 0 = chosen by the tool."""

    derivative_cutoff_hz: float


@dataclass(frozen=True)
class BendingFilterConfig:
    """The 2014 paper's bending filter (eq. 23) on each sensor signal: a second-order low-pass
    (``lowpass_hz`` f_f, ``lowpass_damping`` D) times a second-order lead-lag (numerator
    ``numerator_hz`` f_n, ``numerator_damping`` D_n; denominator ``denominator_hz`` f_d,
    ``denominator_damping`` D_d), each per mode (normal, fault_A, fault_B), discretized by
    Tustin's rule prewarped at ``prewarp_hz``; ``enabled`` False: the law reads the raw
    positions."""

    enabled: bool
    lowpass_hz: tuple[float, float, float]
    lowpass_damping: tuple[float, float, float]
    numerator_hz: tuple[float, float, float]
    numerator_damping: tuple[float, float, float]
    denominator_hz: tuple[float, float, float]
    denominator_damping: tuple[float, float, float]
    prewarp_hz: float


@dataclass(frozen=True)
class AmplifierConfig:
    """The current amplifiers: first-order lag of each coil current [Hz] (0 = ideal) and
    the slowest slew rate of a healthy one [A/s] (0 = none)."""

    bandwidth_hz: float
    slew_rate: float


@dataclass(frozen=True)
class NoiseConfig:
    """White noise the noise propagation assumes: on each sensor [m rms] and on the current
    each coil carries around what its amplifier delivers [A rms]; the largest admissible
    reference noise [A rms]."""

    sensor_rms: float
    current_rms: float
    reference_rms_max: float


@dataclass(frozen=True)
class LimitsConfig:
    """Declared signal ranges: inputs are clamped to them, outputs saturated at them."""

    current_max: float
    sensor_range: float
    current_sensor_range: float
    integrator_max: float


@dataclass(frozen=True)
class FaultConfig:
    """Fault detection (qualified amplifier flag, current-residual CUSUM), touchdown geometry."""

    residual_allowance: float
    residual_min_periods: int
    false_alarm_periods: int
    false_alarm_probability: float
    amp_fault_periods: int
    touchdown_clearance: float
    initial_offset: float
    transfer_time: float
    trip_fraction: float
    trip_periods: int
    vibration_level: float
    vibration_time: float
    landing_time: float


@dataclass(frozen=True)
class LoadConfig:
    """Constant radial force at the COG [N] and its direction [deg, from x towards y]."""

    force: float
    direction_deg: float


@dataclass(frozen=True)
class UnbalanceConfig:
    """Residual unbalance: static eccentricity [m], couple [rad], or an ISO 21940 grade [m/s]."""

    eccentricity: float
    couple: float
    grade: float


@dataclass(frozen=True)
class UnbalanceRejectionConfig:
    """Unbalance rejection by a generalized notch (Herzog et al. 1996) on the sensor signals:
    ``objective`` "force" (the synchronous current -> 0) or "displacement" (the synchronous
    orbit -> 0), fully on over ``band`` [rad/s] and faded in/out over ``fade`` [rad/s] outside
    it, converging at ``epsilon`` [1/s] (notch poles at ``-epsilon / 2``)."""

    enabled: bool
    objective: str
    band: tuple[float, float]
    fade: float
    epsilon: float


@dataclass(frozen=True)
class BoardConfig:
    """The F28335 board around the controller, for the firmware shell (``amb_board.h``).

    ADC channel ``k`` of positions (ADCINA0..3) and currents (ADCINB0..3) reads
    ``value = (code - zero[k]) * gain[k]`` for a 12-bit code; the order is the C interface's
    (``x_seA, x_seB, y_seA, y_seB`` and ``i_xA, i_xB, i_yA, i_yB``). The current references go
    out as PWM duty: 50 % is 0 A, 0 % and 100 % are -/+ ``reference_full_scale``.
    """

    position_gain: tuple[float, float, float, float]
    position_zero: tuple[float, float, float, float]
    current_gain: tuple[float, float, float, float]
    current_zero: tuple[float, float, float, float]
    reference_full_scale: float
    reference_pwm_frequency: float
    speed_baud: int
    speed_timeout: float
    ready_timeout: float
    overrun_limit: int


@dataclass(frozen=True)
class Config:
    """The whole validated configuration.

    ``source`` is the file name used in messages; ``digest`` is the SHA-256 of the canonical
    values (not of the text), so comments and key order do not change generated output.
    ``bending`` holds the ``[[bending]]`` entries (empty: a rigid rotor).
    """

    rotor: Rotor
    bearing_a: Bearing
    bearing_b: Bearing
    sensor_a: float
    sensor_b: float
    speed_max: float
    speed_validity: SpeedValidity
    Ts: float
    schedule: ScheduleConfig
    fault_design: FaultDesign
    normal_design: NormalDesign
    verify: VerifyConfig
    tolerance: ToleranceConfig
    limits: LimitsConfig
    fault: FaultConfig
    load: LoadConfig
    unbalance: UnbalanceConfig
    unbalance_rejection: UnbalanceRejectionConfig
    board: BoardConfig
    law: LawConfig
    bending_filter: BendingFilterConfig
    amplifier: AmplifierConfig
    noise: NoiseConfig
    bending: tuple[BendingMode, ...] = ()
    source: str = DEFAULT_NAME

    @property
    def digest(self) -> str:
        """SHA-256 (hex) of the canonical JSON of every value except ``source`` (and, for a
        rigid rotor, except the keys that only bending modes read: the digest, and so the
        generated C, of a configuration without ``[[bending]]`` is that of the rigid tool)."""
        values = asdict(self)
        values.pop("source")
        if not self.bending:  # a rigid rotor: the keys of bending modes change nothing
            values.pop("bending")
            values["verify"].pop("bending_damping_min")
            values["tolerance"].pop("bending_frequency")
        if not self.unbalance_rejection.enabled:  # off: its keys change nothing
            values.pop("unbalance_rejection")
        canon = json.dumps(values, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canon.encode()).hexdigest()
