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
 *   amplifier enable output (high = enabled), external pull-down: GPIO15 (its internal
 *     pull-up, on from reset like every GPIO >= 12, is switched off first thing in main;
 *     the pull-down, 1.8 kOhm +-5 %, wins against it until then: 190 uA x 1.89 kOhm
 *     = 0.36 V, below V_IL = 0.8 V, SPRS439)
 *   heartbeat to the enable circuit: GPIO0, a plain output the control ISR toggles
 *     (GPATOGGLE) only in a period whose amb_step finished before the next SOCA: a hung or
 *     late step, a stopped ISR or a debugger halt stops it, and the board's retriggerable
 *     monostable drops the amplifiers' enable; its time constant T between (N + 2) Ts and
 *     2 (N + 2) Ts, N = AMB_BOARD_OVERRUN_LIMIT (0.5 ... 1.0 ms at N = 3, Ts = 100 us)
 *   speed from the motor controller: SCI-B receive on GPIO19 (SCIRXDB), see amb_speed.h;
 *     the shell's status frames out on GPIO18 (SCITXDB), see amb_status.h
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
#include "amb_board.h"
#include "amb_fixed.h" /* amb_min32 / amb_max32: MINL / MAXL on the C28x */

/* The API version this shell is written against: a controller generated for another
 * interface must not be linked with it. */
#define AMB_HAL_API_VERSION 1u
#if !defined(AMB_API_VERSION) || (AMB_API_VERSION != AMB_HAL_API_VERSION)
#error "firmware shell: amb_controller.h has another AMB_API_VERSION; build it with the shell that amb-codegen wrote beside it"
#endif

/* The shell's state (amb_fw_status.state). RAM left at any other value reads as NOT_READY:
 * references at 0 A, amplifiers disabled. WAIT is 0, the value of zeroed RAM. */
#define AMB_SHELL_WAIT 0x0000u      /* waiting for both amplifiers to report ready */
#define AMB_SHELL_RUN 0x5AC3u       /* the controller runs */
#define AMB_SHELL_NOT_READY 0x00E1u /* not ready within board.ready_timeout, or started
                                     * by the watchdog: stays off (see amb_isr.c) */
#define AMB_SHELL_FAULT 0x3C96u     /* board.overrun_limit overruns in a row: latched until
                                     * a reset */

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

/* --- the control ISR's conversions and register access, inline -------------------------
 * Everything the ISR does every period is static inline here, so that cl2000 -O2 expands it in
 * the ISR: a call and return cost about 12 cycles and the arguments' set-up (SPRU430 LCR,
 * LRETR; SPRU514, inline function expansion), and FUNC_ALWAYS_INLINE keeps a copy out of
 * flash. Peripheral accesses cost wait states each (SPRS439, peripheral frames), so each
 * register is read once, and written as a whole (.all) where its other bits are write-1
 * actions or read-only: a bit-field assignment is a read-modify-write (SPRU430 AND/OR to
 * memory). */
#ifdef __TMS320C28XX__
#pragma FUNC_ALWAYS_INLINE(amb_hal_asr32)
#pragma FUNC_ALWAYS_INLINE(amb_hal_asr64)
#pragma FUNC_ALWAYS_INLINE(amb_hal_affine32)
#pragma FUNC_ALWAYS_INLINE(amb_hal_affine64)
#pragma FUNC_ALWAYS_INLINE(amb_hal_ref_count)
#pragma FUNC_ALWAYS_INLINE(amb_hal_read_inputs)
#pragma FUNC_ALWAYS_INLINE(amb_hal_write_refs_of)
#pragma FUNC_ALWAYS_INLINE(amb_hal_amp_fault_of)
#pragma FUNC_ALWAYS_INLINE(amb_hal_command_of)
#pragma FUNC_ALWAYS_INLINE(amb_hal_test_pin_high)
#pragma FUNC_ALWAYS_INLINE(amb_hal_test_pin_low)
#pragma FUNC_ALWAYS_INLINE(amb_hal_soc_clear)
#pragma FUNC_ALWAYS_INLINE(amb_hal_soc_seen)
#pragma FUNC_ALWAYS_INLINE(amb_hal_isr_clocks)
#pragma FUNC_ALWAYS_INLINE(amb_hal_enable_set)
#pragma FUNC_ALWAYS_INLINE(amb_hal_enable_off)
#pragma FUNC_ALWAYS_INLINE(amb_hal_zero_refs)
#pragma FUNC_ALWAYS_INLINE(amb_hal_heartbeat)
#pragma FUNC_ALWAYS_INLINE(amb_hal_adc_rearm)
#pragma FUNC_ALWAYS_INLINE(amb_hal_adc_done)
#pragma FUNC_ALWAYS_INLINE(amb_hal_wd_key)
#endif

/* GPADAT masks of the amplifier OK inputs (GPIO12 A, GPIO13 B: low = fault; adjacent, so
 * that a division by the first, a shift for cl2000, makes them bits 0 and 1 of amp_fault,
 * bearing A and B as amb_controller.h numbers them) and of the clear-fault command input
 * (GPIO14). The shell's unsigned right shifts are written as divisions by powers of 2. */
#define AMB_HAL_GPIO_FAULT_A 0x00001000UL
#define AMB_HAL_GPIO_FAULT_B 0x00002000UL
#define AMB_HAL_GPIO_COMMAND 0x00004000UL
/* GPBSET / GPBCLEAR: the ISR test point GPIO34 (bit 2 of port B); GPASET / GPACLEAR: the
 * amplifier enable GPIO15; GPATOGGLE: the heartbeat GPIO0. Writing 0 to a bit of a SET,
 * CLEAR or TOGGLE register does nothing (SPRUFB0, GPIO data registers). */
#define AMB_HAL_GPB_TEST_PIN 0x00000004UL
#define AMB_HAL_GPA_ENABLE 0x00008000UL
#define AMB_HAL_GPA_HEARTBEAT 0x00000001UL
/* ePWM ETFLG / ETCLR: SOCA (bit 2); ETCLR's other bits are write-1 clears (SPRUG04A). */
#define AMB_HAL_ET_SOCA 0x0004u
/* ADCTRL2 as amb_hal_init_adc sets it (SPRU812A): EPWM_SOCA_SEQ1 (bit 8) and INT_ENA_SEQ1
 * (bit 11), an interrupt at every end of sequence (INT_MOD_SEQ1 = 0); RST_SEQ1 (bit 14) is a
 * write-1 action (the sequencer back to CONV00), as are SOC_SEQ1 and RST_SEQ2, written 0. */
#define AMB_HAL_ADCTRL2 0x0900u
#define AMB_HAL_ADCTRL2_RST_SEQ1 0x4000u
/* ADCST: INT_SEQ1_CLR (bit 4); the other writable bit, INT_SEQ2_CLR, is a write-1 clear. */
#define AMB_HAL_ADCST_INT_SEQ1_CLR 0x0010u

/* The shell's arithmetic right shifts of a signed value: floor(x / 2^n). C99 6.5.7p5 leaves
 * >> of a negative value implementation-defined; cl2000 shifts in the sign bit (SPRU514:
 * signed right shifts are arithmetic), like gcc and clang. */
static inline int32_t amb_hal_asr32(int32_t x, uint16_t n)
{
    return x >> n;
}

static inline int64_t amb_hal_asr64(int64_t x, uint16_t n)
{
    return x >> n;
}

/* One ADC channel in int32: (code * gain + offset) >> shift. amb-codegen writes these
 * constants only when every intermediate fits int32 for codes 0..4095 (both ends of the
 * line are checked) and the result equals the int64 form for all 4096 codes
 * (amb_codegen.quantize.board.exact32). A 12-bit code times a 32-bit gain: IMPYL (SPRU430). */
static inline int32_t amb_hal_affine32(uint16_t code, int32_t gain, int32_t offset, uint16_t shift)
{
    return amb_hal_asr32((int32_t)code * gain + offset, shift);
}

/* The int64 form, for a board whose calibration has no exact 32-bit form:
 * |code * gain + offset| < 2^62 and the result fits int32 (amb-codegen checks it). */
static inline int32_t amb_hal_affine64(uint16_t code, int32_t gain, int64_t offset, uint16_t shift)
{
    return (int32_t)amb_hal_asr64((int64_t)code * gain + offset, shift);
}

#if AMB_BOARD_POS_WIDE == 0u
#define AMB_HAL_POS(n, code) \
    amb_hal_affine32((code), AMB_BOARD_POS_GAIN_##n, AMB_BOARD_POS_OFFSET_##n, AMB_BOARD_POS_SHIFT_##n)
#else
#define AMB_HAL_POS(n, code) \
    amb_hal_affine64((code), AMB_BOARD_POS_GAIN_##n, AMB_BOARD_POS_OFFSET_##n, AMB_BOARD_POS_SHIFT_##n)
#endif
#if AMB_BOARD_CUR_WIDE == 0u
#define AMB_HAL_CUR(n, code) \
    amb_hal_affine32((code), AMB_BOARD_CUR_GAIN_##n, AMB_BOARD_CUR_OFFSET_##n, AMB_BOARD_CUR_SHIFT_##n)
#else
#define AMB_HAL_CUR(n, code) \
    amb_hal_affine64((code), AMB_BOARD_CUR_GAIN_##n, AMB_BOARD_CUR_OFFSET_##n, AMB_BOARD_CUR_SHIFT_##n)
#endif

/* The ADC results of this period, converted: the mirror registers hold them right-justified,
 * 0..4095 (SPRU812A, 0x0B00), RESULT(2n) = ADCINAn (position n), RESULT(2n+1) = ADCINBn
 * (current n). */
static inline void amb_hal_read_inputs(amb_input_t *in)
{
    in->pos[0] = AMB_HAL_POS(0, AdcMirror.ADCRESULT0);
    in->cur[0] = AMB_HAL_CUR(0, AdcMirror.ADCRESULT1);
    in->pos[1] = AMB_HAL_POS(1, AdcMirror.ADCRESULT2);
    in->cur[1] = AMB_HAL_CUR(1, AdcMirror.ADCRESULT3);
    in->pos[2] = AMB_HAL_POS(2, AdcMirror.ADCRESULT4);
    in->cur[2] = AMB_HAL_CUR(2, AdcMirror.ADCRESULT5);
    in->pos[3] = AMB_HAL_POS(3, AdcMirror.ADCRESULT6);
    in->cur[3] = AMB_HAL_CUR(3, AdcMirror.ADCRESULT7);
}

/* A current reference [uA] -> compare count of the reference PWM, in [0, TBPRD]. The 32-bit
 * form is one 32x32 product of which only the high word is kept (QMPYL, SPRU430), then int32;
 * it equals the int64 form (i_ref * G + O) >> S for every int32 i_ref
 * (amb_codegen.quantize.board.ref32 gives the proof). The clamp is MAXL, MINL; |i_ref| <=
 * limits.current_max <= board.reference_full_scale keeps the count inside [0, TBPRD], the
 * clamp only guards the PWM against any other value. */
static inline uint16_t amb_hal_ref_count(int32_t i_ref)
{
    const int32_t tbprd = (int32_t)AMB_BOARD_REF_TBPRD;
#if AMB_BOARD_REF_WIDE == 0u
    const int32_t high = (int32_t)amb_hal_asr64((int64_t)i_ref * AMB_BOARD_REF_GAIN, 32u);
    const int32_t c = amb_hal_asr32(high + AMB_BOARD_REF_ADD, AMB_BOARD_REF_SHIFT);
#else
    /* |i_ref * G + O| < 2^62 and G < 2^30 with S >= 32 - 30: the result fits int32 */
    const int32_t c = (int32_t)amb_hal_asr64((int64_t)i_ref * AMB_BOARD_REF_GAIN
                                                 + AMB_BOARD_REF_OFFSET,
                                             AMB_BOARD_REF_SHIFT);
#endif
    return (uint16_t)amb_min32(amb_max32(c, 0), tbprd);
}

/* The references of amb_output_t.i_ref (i_xA, i_xB, i_yA, i_yB) to the compare registers:
 * ePWM2 = amplifier A (2A i_xA, 2B i_yA), ePWM3 = amplifier B (3A i_xB, 3B i_yB); the shadows
 * load at the next CTR = 0. */
static inline void amb_hal_write_refs_of(const int32_t i_ref[4])
{
    EPwm2Regs.CMPA.half.CMPA = amb_hal_ref_count(i_ref[0]);
    EPwm2Regs.CMPB = amb_hal_ref_count(i_ref[2]);
    EPwm3Regs.CMPA.half.CMPA = amb_hal_ref_count(i_ref[1]);
    EPwm3Regs.CMPB = amb_hal_ref_count(i_ref[3]);
}

/* Bit 0: amplifier A's OK line is low (fault, not ready, or a broken wire), bit 1: B; from
 * one GPADAT read. */
static inline uint16_t amb_hal_amp_fault_of(uint32_t gpadat)
{
    return (uint16_t)((~gpadat / AMB_HAL_GPIO_FAULT_A) & 0x00000003UL);
}

/* The (qualified) command line GPIO14 in one GPADAT read: 1 = high. */
static inline uint16_t amb_hal_command_of(uint32_t gpadat)
{
    return (uint16_t)((gpadat / AMB_HAL_GPIO_COMMAND) & 0x00000001UL);
}

static inline void amb_hal_test_pin_high(void)
{
    GpioDataRegs.GPBSET.all = AMB_HAL_GPB_TEST_PIN;
}

static inline void amb_hal_test_pin_low(void)
{
    GpioDataRegs.GPBCLEAR.all = AMB_HAL_GPB_TEST_PIN;
}

/* ETFLG.SOCA latches every SOCA: cleared at the ISR's start (the SOCA that started this
 * conversion), set again at its end means the next conversion has started (an overrun). */
static inline void amb_hal_soc_clear(void)
{
    EPwm1Regs.ETCLR.all = AMB_HAL_ET_SOCA;
}

static inline uint16_t amb_hal_soc_seen(void)
{
    return (uint16_t)((EPwm1Regs.ETFLG.all / AMB_HAL_ET_SOCA) & 1u);
}

/* SYSCLKOUT since the SOCA at CTR = 0 (ePWM1 TBCTR). */
static inline uint16_t amb_hal_isr_clocks(void)
{
    return EPwm1Regs.TBCTR;
}

/* The amplifier enable high when on = 1; on = 0 writes a 0, which changes nothing (GPASET). */
static inline void amb_hal_enable_set(uint16_t on)
{
    GpioDataRegs.GPASET.all = (uint32_t)on * AMB_HAL_GPA_ENABLE;
}

/* The amplifier enable low now (GPACLEAR). */
static inline void amb_hal_enable_off(void)
{
    GpioDataRegs.GPACLEAR.all = AMB_HAL_GPA_ENABLE;
}

/* The duty for 0 A into every reference compare register (their shadows load at CTR = 0). */
static inline void amb_hal_zero_refs(void)
{
    EPwm2Regs.CMPA.half.CMPA = AMB_BOARD_REF_ZERO;
    EPwm2Regs.CMPB = AMB_BOARD_REF_ZERO;
    EPwm3Regs.CMPA.half.CMPA = AMB_BOARD_REF_ZERO;
    EPwm3Regs.CMPB = AMB_BOARD_REF_ZERO;
}

/* The heartbeat GPIO0 toggled when beat = 1; beat = 0 writes a 0, which changes nothing
 * (GPATOGGLE). */
static inline void amb_hal_heartbeat(uint16_t beat)
{
    GpioDataRegs.GPATOGGLE.all = (uint32_t)beat * AMB_HAL_GPA_HEARTBEAT;
}

/* The sequencer back to CONV00 (RST_SEQ1), right after this conversion's results are read:
 * here, early in the period, no later SOCA can have started the next conversion, which a
 * reset at the ISR's end would abort after an overrun (SPRU812A, sequencer reset). */
static inline void amb_hal_adc_rearm(void)
{
    AdcRegs.ADCTRL2.all = (uint16_t)(AMB_HAL_ADCTRL2 | AMB_HAL_ADCTRL2_RST_SEQ1);
}

/* INT_SEQ1 cleared and the next PIE group 1 interrupt accepted, at the ISR's end (SPRU812A,
 * SPRUFB0 PIE: acknowledge last, so that the next ADCINT cannot nest into this one). */
static inline void amb_hal_adc_done(void)
{
    AdcRegs.ADCST.all = AMB_HAL_ADCST_INT_SEQ1_CLR;
    PieCtrlRegs.PIEACK.all = PIEACK_GROUP1;
}

/* --- conversions for the host and other callers (no register access) ------------------- */

/* ADC codes (0..4095) -> amb_input_t with the board calibration (the ISR's own conversion,
 * AMB_HAL_POS / AMB_HAL_CUR); omega [mrad/s] and the amplifier fault bits are passed through;
 * in->speed_ok and in->command are the caller's and left as they are. */
void amb_hal_inputs(const uint16_t pos_code[4], const uint16_t cur_code[4], uint16_t amp_fault,
                    int32_t omega, amb_input_t *in);

/* Current references [uA] -> compare counts of the reference PWM, in [0, TBPRD]. */
void amb_hal_refs(const int32_t i_ref[4], uint16_t cmp[4]);

/* --- set-up, called once from main() with interrupts disabled -------------------------- */
/* The amplifier enable GPIO15 an output driven low and its internal pull-up off: the first
 * thing main() does, and again the first step of amb_hal_init_gpio. */
void amb_hal_enable_low(void);
void amb_hal_init_gpio(void);
void amb_hal_init_adc(void);
void amb_hal_init_pwm(void);
void amb_hal_mux_pwm(void);
void amb_hal_delay_us(uint32_t us);

/* --- register access outside the ISR's period (set-up, the start-up states, the trap) --- */
uint16_t amb_hal_amp_fault(void);
void amb_hal_write_refs(const uint16_t cmp[4]);
void amb_hal_refs_zero(void);
void amb_hal_amp_enable(uint16_t on);

/* --- watchdog: the background loop writes 0x55, the ISR 0xAA only in a period that ended in
 * time, so both must run and the ISR must keep its period: neither the background loop
 * alone, nor a hung or persistently late ISR keeps it alive (4.4 ms, then a reset) ------- */
/* Watchdog keys (SPRUFB0, WDKEY). */
#define AMB_HAL_WDKEY_1 0x0055u
#define AMB_HAL_WDKEY_2 0x00AAu

/* The watchdog off for the start-up (WDDIS = 1) and WDFLAG cleared; returns 1 when the last
 * reset came from the watchdog (WDCR.WDFLAG, SPRUFB0), else 0. Once, first in main(). */
uint16_t amb_hal_wd_off(void);
/* The watchdog on (4.4 ms, reset mode), then locked on: SCSR.WDOVERRIDE cleared. */
void amb_hal_wd_enable(void);
void amb_hal_wd_key_55(void);

/* The ISR's half of the key: 0xAA when good = 1 (the period ended before the next SOCA);
 * good = 0 writes 0, a value that is no key: it does nothing, and the background loop's
 * last 0x55 no longer arms the counter's reset (SPRUFB0, servicing the watchdog: "any other
 * value ... no action", the example key sequences), so a late period never services it. */
static inline void amb_hal_wd_key(uint16_t good)
{
    EALLOW;
    SysCtrlRegs.WDKEY = (uint16_t)((uint32_t)good * AMB_HAL_WDKEY_2); /* good is 0 or 1: no branch */
    EDIS;
}

#endif /* AMB_HAL_H */
