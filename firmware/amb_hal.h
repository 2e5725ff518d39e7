/*
 * amb_hal.h - hardware layer of the AMB firmware shell (TMS320F28335)
 *
 * Hand-written, the same for every design: amb-codegen copies it beside the generated
 * controller. It sits between the generated API (amb_controller.h: amb_input_t in nm / uA /
 * mrad/s, amb_output_t in uA) and the F28335's peripherals; the calibration numbers come
 * ready-made from the generated amb_board.h ([board] of the configuration).
 *
 * Board wiring (one place to change it):
 *   ADC, simultaneous sampling of the pairs (ADCINAn, ADCINBn), n = 0..3, started by ePWM1
 *   SOCA every Ts:
 *     ADCINA0..A3  position sensors x_seA, x_seB, y_seA, y_seB
 *     ADCINB0..B3  current monitors of the coils i_xA, i_xB, i_yA, i_yB
 *   current references, PWM duty (50 % = 0 A), to the amplifiers' reference inputs, one
 *   ePWM module per amplifier so that each amplifier's trip zone stops only its own coils:
 *     EPWM2A (GPIO2) i_xA, EPWM2B (GPIO3) i_yA     amplifier A (bearing A), trip zone TZ1
 *     EPWM3A (GPIO4) i_xB, EPWM3B (GPIO5) i_yB     amplifier B (bearing B), trip zone TZ2
 *   amplifier "OK" outputs (high = ready and no fault), external pull-downs, so that a low
 *   line, a broken wire or an unpowered amplifier all read as a fault:
 *     GPIO12 = TZ1 amplifier A, GPIO13 = TZ2 amplifier B (6-sample input qualification)
 *   clear-fault command (AMB_CMD_CLEAR_FAULT on each rising edge), external pull-down: GPIO14
 *   amplifier enable output (high = enabled), external pull-down: GPIO15
 *   heartbeat to the enable circuit: EPWM1A (GPIO0), a square wave at 1 / Ts that stops
 *     when a debugger halts the CPU (ePWM1 FREE_SOFT = 0)
 *   speed from the motor controller: SCI-B receive on GPIO19 (SCIRXDB), see amb_speed.h
 *   ISR test point (high while the control ISR runs): GPIO34
 *
 * The zero-current state of the references is a high-impedance pin: the board biases each
 * amplifier reference input to mid-scale (50 % = 0 A) with two equal resistors, so that the
 * pins read 0 A through reset, boot and a watchdog reset (the F28335's GPIO0..11 come out of
 * reset as inputs without pull-ups, SPRS439) and while a trip zone holds them high-Z.
 *
 * References: SPRS439 (F28335 data manual), SPRUFB0 (system control and interrupts),
 * SPRU812A (ADC), SPRUG04A (ePWM, trip zone), SPRUFZ5A (SCI), SPRU514 (C28x compiler).
 */
#ifndef AMB_HAL_H
#define AMB_HAL_H

#include <stdint.h>

#include "DSP2833x_Device.h" /* C2000Ware: register files, EALLOW/EDIS, interrupt, cregister */
#include "amb_controller.h"

/* The API version this shell is written against: a controller generated for another
 * interface must not be linked with it. */
#define AMB_HAL_API_VERSION 1u
#if !defined(AMB_API_VERSION) || (AMB_API_VERSION != AMB_HAL_API_VERSION)
#error "firmware shell: amb_controller.h has another AMB_API_VERSION; build it with the shell that amb-codegen wrote beside it"
#endif

/* GPADAT masks of the amplifier OK inputs (GPIO12, GPIO13: low = fault) and of the
 * clear-fault command input (GPIO14). */
#define AMB_HAL_GPIO_FAULT_A 0x00001000UL
#define AMB_HAL_GPIO_FAULT_B 0x00002000UL
#define AMB_HAL_GPIO_COMMAND 0x00004000UL

/* The shell's state (amb_fw_status.state). RAM left at any other value reads as NOT_READY:
 * references at 0 A, amplifiers disabled. WAIT is 0, the value of zeroed RAM. */
#define AMB_SHELL_WAIT 0x0000u      /* waiting for both amplifiers to report ready */
#define AMB_SHELL_RUN 0x5AC3u       /* the controller runs */
#define AMB_SHELL_NOT_READY 0x00E1u /* not ready within board.ready_timeout: stays off */

/* Diagnostics of the running firmware, for the debugger's watch window or a monitor. */
typedef struct {
    uint32_t periods;        /* control ISR runs since start */
    uint16_t mode;           /* amb_output_t.mode of the last period */
    uint16_t flags_seen;     /* OR of every amb_output_t.flags since start (sticky) */
    uint16_t isr_clocks;     /* SYSCLKOUT from the SOCA to the end of the last ISR (ePWM1 TBCTR) */
    uint16_t isr_clocks_max; /* the largest isr_clocks */
    uint16_t overruns;       /* ISRs still running when the next SOCA started the ADC */
    uint16_t speed_stale;    /* 1: no valid speed frame for AMB_BOARD_SPEED_TIMEOUT periods */
    uint16_t watchdog_reset; /* 1: the last reset came from the watchdog (WDCR.WDFLAG) */
    uint16_t state;          /* AMB_SHELL_* */
    uint16_t speed_ok;       /* amb_input_t.speed_ok of the last period */
    uint16_t enabled;        /* 1: the amplifier enable output is asserted */
    uint32_t isr_cycles;     /* CPU cycles of the last ISR, first to last statement (CPU timer 2) */
    uint32_t isr_cycles_max; /* the largest isr_cycles: compare with amb-codegen's worst case */
} amb_fw_status_t;

extern volatile amb_fw_status_t amb_fw_status;

/* The controller's input and output of the last period (amb_isr.c), for the debugger. */
extern amb_input_t amb_isr_in;
extern amb_output_t amb_isr_out;

/* Every field of amb_fw_status to 0 (amb_isr.c). */
void amb_fw_status_reset(void);

/* The control ISR's start: state AMB_SHELL_WAIT, amplifiers disabled (amb_isr.c). */
void amb_isr_reset(void);

/* The peripherals in their fail-safe order, the controller and the control ISR started
 * (main.c, after the clocks, the flash and the PIE). */
void amb_start(void);

/* The control ISR (PIE group 1, INT1.6 ADCINT), in amb_isr.c. */
interrupt void amb_adc_isr(void);

/* CPU timer 2 free running at SYSCLKOUT, for the ISR's cycle count (amb_isr.c); once from
 * main() before interrupts are enabled. */
void amb_isr_timer_init(void);

/* --- conversions (no register access) ------------------------------------------------ */

/* ADC codes (0..4095) -> amb_input_t with the board calibration; omega [mrad/s] and the
 * amplifier fault bits are passed through. */
void amb_hal_inputs(const uint16_t pos_code[4], const uint16_t cur_code[4], uint16_t amp_fault,
                    int32_t omega, amb_input_t *in);

/* Current references [uA] -> compare counts of the reference PWM, in [0, TBPRD]. */
void amb_hal_refs(const int32_t i_ref[4], uint16_t cmp[4]);

/* --- set-up, called once from main() with interrupts disabled -------------------------- */
void amb_hal_init_gpio(void);
void amb_hal_init_adc(void);
void amb_hal_init_pwm(void);
void amb_hal_mux_pwm(void);
void amb_hal_delay_us(uint32_t us);

/* --- the control ISR's register access -------------------------------------------------- */
void amb_hal_read_adc(uint16_t pos_code[4], uint16_t cur_code[4]);
uint16_t amb_hal_amp_fault(void);
void amb_hal_write_refs(const uint16_t cmp[4]);
void amb_hal_refs_zero(void);
void amb_hal_amp_enable(uint16_t on);
uint16_t amb_hal_command_pin(void);
void amb_hal_test_pin(uint16_t on);
uint16_t amb_hal_isr_clocks(void);
uint16_t amb_hal_soc_seen(void);
void amb_hal_adc_done(void);

/* --- watchdog: the background loop writes 0x55, the ISR 0xAA, so both must run: neither
 * the background loop alone nor a hung ISR keeps it alive (4.4 ms, then a reset) -------- */
void amb_hal_wd_enable(void);
void amb_hal_wd_key_55(void);
void amb_hal_wd_key_aa(void);

#endif /* AMB_HAL_H */
