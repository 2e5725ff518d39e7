"""The context of ``amb_config.h``: every constant of the generated C, each a finished
literal with its physical value and its source in the configuration."""

from __future__ import annotations

from amb_codegen import interface
from amb_codegen.emit.render.names import i32
from amb_codegen.emit.render.scheduler import grid_read
from amb_codegen.fixed import SUM_BITS, SUM_MAX, T_BITS, describe_raw
from amb_codegen.quantize import Quantized
from amb_codegen.quantize.detector import ALPHA_BITS
from amb_codegen.quantize.recovery import recovery


def constants(qz: Quantized) -> list[dict[str, str]]:
    lim, sc = qz.limits, qz.sched
    f = lim.frac_bits
    cur = (interface.CUR_PER_A, "A")
    out = [
        (
            "AMB_POS_MAX",
            i32(lim.pos_max),
            describe_raw(lim.pos_max, interface.POS_PER_M, "m") + ": limits.sensor_range [nm]",
        ),
        (
            "AMB_CUR_MAX",
            i32(lim.cur_max),
            describe_raw(lim.cur_max, *cur) + ": limits.current_sensor_range [uA]",
        ),
        (
            "AMB_OMEGA_MAX",
            i32(lim.omega_max),
            describe_raw(lim.omega_max, interface.OMEGA_PER_RAD_S, "rad/s")
            + ": speed.max [mrad/s]",
        ),
        (
            "AMB_IREF_MAX",
            i32(lim.iref_max),
            describe_raw(lim.iref_max, *cur) + ": limits.current_max [uA]",
        ),
        ("AMB_FRAC_BITS", f"{f}u", "integrator format: uA with this many fraction bits"),
        ("AMB_SUM_BITS", f"{SUM_BITS}u", "a row's rounded sum of products is narrowed to 2^this"),
        ("AMB_SUM_ONE", f"INT64_C({1 << SUM_BITS})", f"2^{SUM_BITS}"),
        (
            "AMB_SUM_MAX",
            f"INT32_C({SUM_MAX})",
            f"{SUM_MAX / 1e6:.6g} A: a row's sum of products' clamp [uA]",
        ),
        (
            "AMB_S_MAX",
            i32(lim.s_max),
            describe_raw(lim.s_max, interface.CUR_PER_A << f, "A")
            + f": limits.integrator_max [uA, Q{f}]",
        ),
        *_detector_constants(qz),
        (
            "AMB_TRANSFER_SHIFT",
            f"{lim.transfer_shift}u",
            f"switchover transfer decay 2^-n per period: time constant ~"
            f"{(1 << lim.transfer_shift) * qz.Ts * 1e3:.3g} ms (fault.transfer_time)",
        ),
        (
            "AMB_TRANSFER_MIN",
            i32(1 << lim.transfer_shift),
            "a transfer below this magnitude [uA] is set to 0",
        ),
        (
            "AMB_TRANSFER_MAX",
            i32(lim.transfer_max),
            describe_raw(lim.transfer_max, *cur) + ": transfer clamp, 2 limits.current_max [uA]",
        ),
        ("AMB_SCHED_DIVIDER", f"{lim.divider}u", "schedule.update_divider [periods]"),
        ("AMB_SCHED_POINTS", f"{sc.points}u", "schedule.points"),
        (
            "AMB_SPEED_HOLD",
            f"{sc.hold_periods}UL",
            f"periods the last valid speed is held: speed.validity.hold_time "
            f"{sc.hold_periods * qz.Ts * 1e3:.6g} ms",
        ),
    ]
    out += [
        ("AMB_T_BITS", f"{T_BITS}u", "fraction bits of the grid position and weight"),
        ("AMB_T_ONE", i32(1 << T_BITS), "one grid interval"),
        (
            "AMB_MAX_STRIDE",
            f"{max(1, *(t.storage.set_size for t in qz.modes.values()))}u",
            "largest gain set [int32] (at least 1)",
        ),
    ]
    out += [
        (
            "AMB_SCHED_RECIP",
            f"INT32_C({sc.recip})",
            f"grid points per mrad/s, Q{T_BITS + sc.recip_shift}",
        ),
        ("AMB_SCHED_RECIP_SHIFT", f"{sc.recip_shift}u", "shift of w * AMB_SCHED_RECIP"),
    ]
    if grid_read(qz):
        out.append(("AMB_SCHED_LAST_J", i32(sc.points - 2), "last lower index of an interval"))
    out += _recovery_constants(qz)
    seen: dict[str, None] = {}
    for t in sorted(qz.modes.values(), key=lambda t: t.code):
        for term in t.law.terms:
            for c in term.constants():
                if c[0] not in seen:
                    seen[c[0]] = None
                    out.append(c)
    return [{"name": n, "literal": lit, "doc": doc} for n, lit, doc in out]


def _detector_constants(qz: Quantized) -> list[tuple[str, str, str]]:
    """The fault detector's constants (:mod:`amb_codegen.quantize.detector`)."""
    d = qz.limits.detector
    cur = (interface.CUR_PER_A, "A")
    return [
        (
            "AMB_DET_ALPHA",
            i32(d.alpha_q),
            f"amplifier lag step 1 - exp(-2 pi f_a Ts) = {d.alpha:.6g}: amplifier.bandwidth_hz "
            f"[Q{ALPHA_BITS}]",
        ),
        ("AMB_DET_ALPHA_BITS", f"{ALPHA_BITS}u", "fraction bits of AMB_DET_ALPHA"),
        (
            "AMB_DET_SLEW",
            i32(d.slew),
            describe_raw(d.slew, *cur) + " per period: amplifier.slew_rate * Ts [uA]",
        ),
        (
            "AMB_DET_ALLOWANCE",
            i32(d.allowance),
            describe_raw(d.allowance, *cur) + ": CUSUM allowance, fault.residual_allowance [uA]",
        ),
        (
            "AMB_DET_LIMIT",
            i32(d.limit),
            describe_raw(d.limit, *cur)
            + f" periods: CUSUM threshold, false alarm <= {d.false_alarm_bound:.2g} in "
            "fault.false_alarm_periods [uA]",
        ),
        (
            "AMB_DET_CLIP",
            i32(d.clip),
            describe_raw(d.clip, *cur)
            + ": largest residual a period counts, so that the CUSUM needs "
            "fault.residual_min_periods periods [uA]",
        ),
        (
            "AMB_AMP_FAULT_PERIODS",
            f"{d.amp_periods}u",
            "consecutive amp_fault periods that count: fault.amp_fault_periods",
        ),
    ]


def _recovery_constants(qz: Quantized) -> list[tuple[str, str, str]]:
    """The recovery's constants (:mod:`amb_codegen.quantize.recovery`)."""
    rc = recovery(qz.limits, qz.Ts)
    cur = (interface.CUR_PER_A, "A")
    ms = 1e3 * qz.Ts
    return [
        ("AMB_PROBE_CURRENT", i32(rc.probe), describe_raw(rc.probe, *cur) + ": recovery probe"),
        (
            "AMB_PROBE_FOLLOW",
            i32(rc.follow),
            describe_raw(rc.follow, *cur) + ": a probed coil carrying less does not follow",
        ),
        ("AMB_PROBE_ON", f"{rc.probe_on}u", f"probe on [periods] ({rc.probe_on * ms:g} ms)"),
        ("AMB_PROBE_CHECK", f"{rc.probe_check}u", "the last periods of the probe checked"),
        (
            "AMB_PROBE_TOTAL",
            f"{rc.probe_total}u",
            f"probe and release [periods] ({rc.probe_total * ms:g} ms)",
        ),
        (
            "AMB_LIFT_PERIODS",
            f"{rc.lift_periods}u",
            f"lift-off ramp [periods] ({rc.lift_periods * qz.Ts:g} s)",
        ),
        (
            "AMB_LIFT_RECIP",
            f"UINT32_C({rc.lift_recip})",
            "2^AMB_LIFT_SHIFT / AMB_LIFT_PERIODS, rounded",
        ),
        ("AMB_LIFT_SHIFT", f"{rc.lift_shift}u", "fraction bits of AMB_LIFT_RECIP"),
        ("AMB_LIFT_FRAC", f"{rc.lift_frac}u", "fraction bits of the lift-off's ramp"),
        ("AMB_LIFT_ONE", f"INT32_C({1 << rc.lift_frac})", "1 nm in the lift-off's ramp"),
        (
            "AMB_LIFT_STEP_SHIFT",
            f"{rc.lift_shift - rc.lift_frac}u",
            "shift of y0 AMB_LIFT_RECIP to the ramp's step per period",
        ),
        (
            "AMB_LAND_PERIODS",
            f"{rc.land_periods}u",
            f"landing ramp [periods] ({rc.land_periods * qz.Ts:g} s: fault.landing_time)",
        ),
        (
            "AMB_LAND_HOLD",
            f"{rc.land_hold}u",
            f"landing's hold at its target before OFF [periods] ({rc.land_hold * ms:g} ms)",
        ),
        (
            "AMB_LAND_TOTAL",
            f"{rc.land_total}u",
            f"landing, ramp and hold [periods] ({rc.land_total * qz.Ts:g} s)",
        ),
        (
            "AMB_LAND_RECIP",
            f"UINT32_C({rc.land_recip})",
            "2^AMB_LIFT_SHIFT / AMB_LAND_PERIODS, rounded",
        ),
        *_trip_constants(qz),
    ]


def _trip_constants(qz: Quantized) -> list[tuple[str, str, str]]:
    """The trips' constants (:mod:`amb_codegen.quantize.protection`)."""
    pr = qz.limits.protection
    unit = (1 << pr.shift) * 1e-3  # um per count of a shifted position

    def radius(r2: int) -> str:
        return f"({unit * r2**0.5:.4g} um)^2"

    return [
        ("AMB_TRIP_SHIFT", f"{pr.shift}u", f"a trip's position unit: 2^this nm ({unit:g} um)"),
        (
            "AMB_TRIP_R2",
            i32(pr.trip_r2),
            f"{radius(pr.trip_r2)}: position trip's squared radius (fault.trip_fraction of "
            "fault.touchdown_clearance)",
        ),
        (
            "AMB_TRIP_PERIODS",
            f"{pr.trip_periods}u",
            "consecutive periods beyond it that trip: fault.trip_periods",
        ),
        (
            "AMB_VIB_SHIFT",
            f"{pr.vib_shift}u",
            f"vibration low-pass 2^-n per period: time constant ~"
            f"{(1 << pr.vib_shift) * qz.Ts * 1e3:.3g} ms (fault.vibration_time)",
        ),
        (
            "AMB_VIB_R2",
            i32(pr.vib_r2),
            f"{radius(pr.vib_r2)}: vibration trip's low-passed squared radius "
            "(fault.vibration_level of fault.touchdown_clearance)",
        ),
    ]
