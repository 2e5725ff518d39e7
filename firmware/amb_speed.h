/*
 * amb_speed.h - the rotor speed from the motor controller (AMB firmware shell, TMS320F28335)
 *
 * Interface: SCI-B (GPIO19 = SCIRXDB), 8 data bits, no parity, 1 stop bit, at
 * board.speed_baud (AMB_BOARD_SPEED_BRR_*). The motor controller sends, at least every
 * board.speed_timeout / 2, a frame of 7 bytes:
 *
 *     0xA5 0x5A  w0 w1 w2 w3  crc
 *
 * w = the rotor speed in mrad/s, int32 little endian (w0 lowest), signed; crc = CRC-8
 * (polynomial 0x07, initial value 0, no reflection: CRC-8/SMBUS) of w0..w3. A frame with a
 * wrong CRC, a framing error or lost bytes is dropped and the receiver hunts for 0xA5 0x5A
 * again.
 *
 * The background loop polls the receive FIFO (amb_speed_poll); the control ISR takes the
 * newest complete value once per period (amb_speed_isr) and judges it. speed_ok (passed to
 * amb_step as amb_input_t.speed_ok) is 1 only while all of these hold:
 *   - a frame was accepted since start (0 until then: after a restart at speed, omega = 0
 *     is not the rotor's speed);
 *   - the last accepted frame is younger than AMB_BOARD_SPEED_TIMEOUT periods
 *     (board.speed_timeout);
 *   - no frame was lost (CRC, framing, overflow) or rejected since the last accepted one;
 * and a frame is accepted only when plausible: w in [0, speed.max] (AMB_BOARD_SPEED_MAX) and
 * |w - w_last| <= speed.validity.rate_max * (periods since w_last) * Ts + 1 mrad/s, the rate limit
 * a pump's run-up or coast-down never exceeds. A rejected frame leaves the last accepted
 * value in force (omega is held), with speed_ok = 0; the controller decides what to do with
 * it. The allowance grows with the time since the last accepted frame, so after an outage
 * the speed the rotor reached meanwhile is accepted again.
 */
#ifndef AMB_SPEED_H
#define AMB_SPEED_H

#include <stdint.h>

/* Receiver statistics (wrap around). */
typedef struct {
    uint16_t frames;   /* frames with a valid CRC */
    uint16_t errors;   /* dropped frames, SCI receive errors and FIFO overflows */
    uint16_t rejected; /* frames with a valid CRC outside the range or the rate limit */
} amb_speed_stats_t;

/* The speed as the control ISR sees it in one period. */
typedef struct {
    int32_t omega;  /* the last accepted speed [mrad/s], 0 until the first */
    uint16_t ok;    /* amb_input_t.speed_ok: 1 = fresh and plausible (see above) */
    uint16_t stale; /* 1: no accepted frame for AMB_BOARD_SPEED_TIMEOUT periods */
} amb_speed_sample_t;

extern volatile amb_speed_stats_t amb_speed_stats;

/* SCI-B set-up; the receiver starts hunting for a frame. Interrupts disabled. */
void amb_speed_init(void);

/* Background loop: move every received byte through the frame parser. */
void amb_speed_poll(void);

/* One received byte (the SCIRXBUF word: data in bits 7..0, FIFO framing and parity errors
 * in bits 15, 14). A completed valid frame becomes the newest speed. */
void amb_speed_byte(uint16_t rx);

/* Control ISR, once per period: the held speed and its validity. */
void amb_speed_isr(amb_speed_sample_t *out);

#endif /* AMB_SPEED_H */
