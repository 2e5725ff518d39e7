/*
 * amb_isr.c - the control interrupt of the AMB firmware shell (TMS320F28335)
 *
 * ePWM1 starts the ADC every Ts (SOCA at CTR = 0); the end of the conversion sequence raises
 * ADCINT (PIE group 1, INT1.6), and this ISR runs one period of the generated controller:
 * ADC codes -> amb_input_t (board calibration), amb_step, references -> PWM compare
 * registers (loaded at the carrier's next zero, within 20 us at 50 kHz), watchdog key.
 *
 * Timing as the C interface defines it: the positions and currents of period k are sampled at the
 * period's start, the references computed from them act for the rest of period k, and the
 * currents sampled at the start of period k+1 are the ones the references of period k
 * produced (plus the amplifier's own current-loop lag). Budget: 15 000 SYSCLKOUT per period;
 * amb_fw_status.isr_clocks shows the time used.
 */
#include "amb_hal.h"
#include "amb_speed.h"

#ifdef __TMS320C28XX__
#pragma CODE_SECTION(amb_adc_isr, "ramfuncs")
#endif

volatile amb_fw_status_t amb_fw_status;

static amb_input_t amb_in;
static amb_output_t amb_out;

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
}

interrupt void amb_adc_isr(void)
{
    uint16_t pos_code[4];
    uint16_t cur_code[4];
    uint16_t cmp[4];
    uint16_t stale = 0u;
    int32_t omega;
    uint16_t clocks;

    amb_hal_test_pin(1u);
    (void)amb_hal_soc_seen(); /* the SOCA that started this conversion */

    amb_hal_read_adc(pos_code, cur_code);
    omega = amb_speed_isr(&stale);
    amb_hal_inputs(pos_code, cur_code, amb_hal_amp_fault(), omega, &amb_in);
    /* a speed older than board.speed_timeout is not to be trusted (the controller holds the
     * last valid speed, then runs its fallback gains) */
    amb_in.speed_ok = (stale == 0u) ? 1u : 0u;
    amb_step(&amb_in, &amb_out);
    amb_hal_refs(amb_out.i_ref, cmp);
    amb_hal_write_refs(cmp);

    /* second half of the watchdog key (the background loop writes the first) */
    amb_hal_wd_key_aa();

    clocks = amb_hal_isr_clocks();
    amb_fw_status.periods = amb_fw_status.periods + 1UL;
    amb_fw_status.mode = amb_out.mode;
    amb_fw_status.flags_seen = (uint16_t)(amb_fw_status.flags_seen | amb_out.flags);
    amb_fw_status.speed_stale = stale;
    amb_fw_status.isr_clocks = clocks;
    amb_fw_status.isr_clocks_max =
        (clocks > amb_fw_status.isr_clocks_max) ? clocks : amb_fw_status.isr_clocks_max;
    if (amb_hal_soc_seen() != 0u) {
        amb_fw_status.overruns = (uint16_t)(amb_fw_status.overruns + 1u);
    }

    amb_hal_test_pin(0u);
    amb_hal_adc_done();
}
