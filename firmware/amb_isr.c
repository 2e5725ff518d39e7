/*
 * amb_isr.c - the control interrupt of the AMB firmware shell (TMS320F28335)
 *
 * ePWM1 starts the ADC every Ts (SOCA at CTR = 0); the end of the conversion sequence raises
 * ADCINT (PIE group 1, INT1.6), and this ISR runs one period of the generated controller:
 * ADC codes -> amb_input_t (board calibration, speed and its validity, command), the ADC
 * sequencer re-armed, amb_step, references -> PWM compare registers (loaded at the carrier's
 * next zero, within 20 us at 50 kHz); then, only if the period ended before the next SOCA,
 * the heartbeat toggle (only after an amb_step) and the watchdog key.
 *
 * Timing as the C interface defines it: the positions and currents of period k are sampled at the
 * period's start, the references computed from them act for the rest of period k, and the
 * currents sampled at the start of period k+1 are the ones the references of period k
 * produced (plus the amplifier's own current-loop lag). Budget: 15 000 SYSCLKOUT per period;
 * amb_fw_status.isr_clocks shows the time used since the SOCA, amb_fw_status.isr_cycles the
 * ISR's own cycles (CPU timer 2).
 *
 * Start-up and supervision (amb_fw_status.state):
 *   AMB_SHELL_WAIT       references at 0 A, amplifiers disabled, amb_step not run, until
 *                        both amplifiers' OK lines are high in one period; then amb_init
 *                        (the controller from its initial state) and RUN. An amplifier still
 *                        powering up is "not ready", not "failed": the controller never sees it.
 *   AMB_SHELL_RUN        amb_step every period; the amplifier enable goes high at the end of
 *                        the first period that ran amb_step without an overrun.
 *   AMB_SHELL_NOT_READY  0 A, amplifiers disabled, amb_step not run. Entered when the
 *                        amplifiers were not ready within board.ready_timeout (or from RAM at
 *                        any other value): left only by a reset. Entered at start when the
 *                        last reset came from the watchdog (WDCR.WDFLAG, amb_hal_wd_off): the
 *                        rotor may still spin, and the shell does not levitate until
 *                        commanded, i.e. until a rising edge of the command line (GPIO14),
 *                        which sends it to WAIT (and from there, with both amplifiers ready,
 *                        to amb_init and RUN).
 *   AMB_SHELL_FAULT      AMB_BOARD_OVERRUN_LIMIT consecutive overruns: in the period of the
 *                        last one the enable drops and the references go to 0 A; latched
 *                        until a reset (amb_step is not run again).
 * An overrun: the next SOCA came before this ISR's end (ePWM1 ETFLG.SOCA). Only a period that
 * ended in time writes the watchdog's second key (the background loop writes the first, so
 * a hang of either, or an ISR that overruns every period, resets the device), and only such
 * a period that ran amb_step toggles the heartbeat (so a hung or late step stops it, and the
 * board's monostable drops the amplifiers' enable within its time constant).
 */
#include "amb_hal.h"
#include "amb_board.h"
#include "amb_speed.h"
#include "amb_log.h"

#ifdef __TMS320C28XX__
#pragma CODE_SECTION(amb_adc_isr, "ramfuncs")
#pragma CODE_SECTION(amb_isr_wait, "ramfuncs")
#pragma FUNC_ALWAYS_INLINE(amb_isr_cycles)
#pragma FUNC_ALWAYS_INLINE(amb_isr_command)
#pragma FUNC_ALWAYS_INLINE(amb_isr_late)
#endif

volatile amb_fw_status_t amb_fw_status;

/* --- the ISR's cycle count (CPU timer 2) ------------------------------------------------
 * CPU timer 2 counts SYSCLKOUT down from 0xFFFFFFFF and reloads (SPRUFB0, CPU timers;
 * prescaler 1): the difference of two reads, modulo 2^32, is the CPU cycles between them.
 * The ISR reads it first and last and keeps the largest difference in
 * amb_fw_status.isr_cycles_max, the figure to compare with the upper bound amb-codegen counts
 * from the generated C less the ISR's entry and exit outside these two reads (62 cycles:
 * latency, the automatic and the FPU32 context save, IRET; its build summary); the background
 * loop sends both in its status frames on SCI-B (amb_status.h). */
void amb_isr_timer_init(void)
{
    EALLOW;
    SysCtrlRegs.PCLKCR3.bit.CPUTIMER2ENCLK = 1u;
    EDIS;
    CpuTimer2Regs.TCR.bit.TSS = 1u;
    CpuTimer2Regs.PRD.all = 0xFFFFFFFFUL;
    CpuTimer2Regs.TPR.all = 0u;
    CpuTimer2Regs.TPRH.all = 0u;
    CpuTimer2Regs.TCR.bit.TRB = 1u;
    CpuTimer2Regs.TCR.bit.TSS = 0u;
}

static inline void amb_isr_cycles(uint32_t start)
{
    const uint32_t used = start - CpuTimer2Regs.TIM.all; /* down counter, modulo 2^32 */
    amb_fw_status.isr_cycles = used;
    amb_fw_status.isr_cycles_max =
        (used > amb_fw_status.isr_cycles_max) ? used : amb_fw_status.isr_cycles_max;
}
/* --- end of the ISR's cycle count ------------------------------------------------------ */


amb_input_t amb_isr_in;
amb_output_t amb_isr_out;

/* The shell's state, the periods waited for the amplifiers, the enable output's state, the
 * command pin's level in the last period, the overruns in a row, and 1 while NOT_READY may be
 * left by the command (after a watchdog reset). */
static uint16_t amb_isr_state;
static uint32_t amb_isr_waited;
static uint16_t amb_isr_enabled;
static uint16_t amb_isr_command_pin;
static uint16_t amb_isr_overrun_run;
static uint16_t amb_isr_release;

static void amb_isr_wait(uint16_t amp_fault, uint16_t command);

void amb_fw_status_reset(void)
{
    amb_fw_status.periods = 0UL;
    amb_fw_status.mode = 0u;
    amb_fw_status.flags_seen = 0u;
    amb_fw_status.isr_clocks = 0u;
    amb_fw_status.isr_clocks_max = 0u;
    amb_fw_status.overruns = 0u;
    amb_fw_status.speed_stale = 0u;
    amb_fw_status.watchdog_reset = 0u;
    amb_fw_status.state = AMB_SHELL_WAIT;
    amb_fw_status.speed_ok = 0u;
    amb_fw_status.enabled = 0u;
    amb_fw_status.isr_cycles = 0UL;
    amb_fw_status.isr_cycles_max = 0UL;
}

/* After a watchdog reset (amb_fw_status.watchdog_reset, set by main from WDCR.WDFLAG before
 * amb_start) the shell starts in NOT_READY, to be left by the command only. */
void amb_isr_reset(void)
{
    const uint16_t watchdog = (amb_fw_status.watchdog_reset != 0u) ? 1u : 0u;
    amb_hal_amp_enable(0u);
    amb_isr_state = (watchdog != 0u) ? AMB_SHELL_NOT_READY : AMB_SHELL_WAIT;
    amb_isr_release = watchdog;
    amb_isr_waited = 0UL;
    amb_isr_enabled = 0u;
    amb_isr_command_pin = 1u; /* a line already high at start is not a command */
    amb_isr_overrun_run = 0u;
    amb_fw_status.state = amb_isr_state;
}

/* Not running: references at 0 A, amplifiers disabled; FAULT stays; NOT_READY stays, but
 * after a watchdog reset the command (a rising edge of the command line) sends it to WAIT;
 * from WAIT, start the controller once both amplifiers report ready, or give up after
 * AMB_BOARD_READY_TIMEOUT periods. */
static void amb_isr_wait(uint16_t amp_fault, uint16_t command)
{
    amb_hal_refs_zero();
    amb_hal_amp_enable(0u);
    amb_isr_enabled = 0u;
    if (amb_isr_state == AMB_SHELL_FAULT) {
        amb_isr_release = 0u; /* latched until a reset */
    } else if (amb_isr_state != AMB_SHELL_WAIT) {
        if ((amb_isr_release != 0u) && (command != 0u)) {
            amb_isr_state = AMB_SHELL_WAIT;
            amb_isr_waited = 0UL;
            amb_isr_release = 0u;
        } else {
            amb_isr_state = AMB_SHELL_NOT_READY;
        }
    } else if (amp_fault == 0u) {
        amb_init();
        amb_isr_state = AMB_SHELL_RUN;
    } else if (amb_isr_waited >= AMB_BOARD_READY_TIMEOUT) {
        amb_isr_state = AMB_SHELL_NOT_READY;
    } else {
        amb_isr_waited = amb_isr_waited + 1UL;
    }
}

/* AMB_CMD_CLEAR_FAULT in the one period the (qualified) command line goes high; pin: its
 * level in this period (amb_hal_command_of). */
static inline uint16_t amb_isr_command(uint16_t pin)
{
    const uint16_t rising = (uint16_t)(pin & (amb_isr_command_pin ^ 1u));
    amb_isr_command_pin = pin;
    return amb_bit_nz16(rising, AMB_CMD_CLEAR_FAULT); /* no branch (amb_fixed.h) */
}

/* The overruns in a row, this period's included (seen = 1: it overran), at most
 * AMB_BOARD_OVERRUN_LIMIT. */
static inline uint16_t amb_isr_late(uint16_t seen)
{
    /* seen is 0 or 1: the count times seen, at most the limit (MINL; no branch) */
    const uint16_t next = (uint16_t)(amb_isr_overrun_run + 1u);
    const uint16_t run = (uint16_t)((uint32_t)seen * next);
    amb_isr_overrun_run = (uint16_t)amb_min32((int32_t)run, (int32_t)AMB_BOARD_OVERRUN_LIMIT);
    return amb_isr_overrun_run;
}

/* One period. Every HAL and speed-link step it takes is static inline (amb_hal.h,
 * amb_speed.h), so that the period makes one call, amb_step; the GPIO inputs are read once,
 * and the overrun count, the enable, the heartbeat and the watchdog key are written without
 * a branch (a SET, CLEAR or TOGGLE register written 0, or WDKEY written 0, does nothing). */
interrupt void amb_adc_isr(void)
{
    const uint32_t start = CpuTimer2Regs.TIM.all; /* the ISR's cycle count (CPU timer 2) */
    uint32_t gpadat;
    uint16_t amp_fault;
    uint16_t command;
    uint16_t stepped = 0u;
    uint16_t seen;
    uint16_t good;
    uint16_t go;
    uint16_t clocks;
    amb_speed_sample_t speed;

    amb_hal_test_pin_high();
    amb_hal_soc_clear(); /* the SOCA that started this conversion */

    gpadat = GpioDataRegs.GPADAT.all; /* the OK lines and the command line, sampled at once */
    amp_fault = amb_hal_amp_fault_of(gpadat);
    command = amb_isr_command(amb_hal_command_of(gpadat));
    amb_speed_period(&speed);
    if (amb_isr_state == AMB_SHELL_RUN) {
        amb_hal_read_inputs(&amb_isr_in); /* this conversion's results */
        amb_hal_adc_rearm();              /* then at once the sequencer back to CONV00 */
        amb_isr_in.omega = speed.omega;
        amb_isr_in.amp_fault = amp_fault;
        amb_isr_in.speed_ok = speed.ok;
        amb_isr_in.command = command;
        amb_step(&amb_isr_in, &amb_isr_out);
        amb_hal_write_refs_of(amb_isr_out.i_ref);
        stepped = 1u;
    } else {
        amb_hal_adc_rearm(); /* no results wanted: the sequencer back to CONV00 at once */
        amb_isr_wait(amp_fault, command);
    }

    clocks = amb_hal_isr_clocks();
    amb_fw_status.periods = amb_fw_status.periods + 1UL;
    amb_fw_status.mode = amb_isr_out.mode;
    amb_fw_status.flags_seen = (uint16_t)(amb_fw_status.flags_seen | amb_isr_out.flags);
    amb_fw_status.speed_stale = speed.stale;
    amb_fw_status.speed_ok = speed.ok;
    amb_fw_status.isr_clocks = clocks;
    amb_fw_status.isr_clocks_max = (uint16_t)amb_max32((int32_t)clocks,
                                                       (int32_t)amb_fw_status.isr_clocks_max);
    seen = amb_hal_soc_seen(); /* 1: the next SOCA came before this ISR's end, an overrun */
    amb_fw_status.overruns = (uint16_t)(amb_fw_status.overruns + seen);
    if (amb_isr_late(seen) >= AMB_BOARD_OVERRUN_LIMIT) {
        /* the ISR no longer fits the period: enable low and 0 A now, FAULT until a reset */
        amb_hal_enable_off();
        amb_hal_zero_refs();
        amb_isr_state = AMB_SHELL_FAULT;
        amb_isr_enabled = 0u;
    }
    good = (uint16_t)(seen ^ 1u); /* this period ended in time */
    /* the first good period: the controller ran and its references are in place in time */
    go = (uint16_t)(stepped & good & (amb_isr_enabled ^ 1u));
    amb_hal_enable_set(go);
    amb_isr_enabled = (uint16_t)(amb_isr_enabled | go);
    amb_hal_heartbeat((uint16_t)(stepped & good)); /* the loop ran, in time */
    amb_hal_wd_key(good); /* second half of the watchdog key (the background loop: 0x55) */
    amb_fw_status.state = amb_isr_state;
    amb_fw_status.enabled = amb_isr_enabled;
    amb_log_period(amb_isr_out.flags, amb_isr_out.mode, speed.ok, seen, amb_isr_enabled);

    amb_hal_test_pin_low();
    amb_hal_adc_done();
    amb_isr_cycles(start);
}
