/*
 * amb_speed.h - the rotor speed from the motor controller (AMB firmware shell, TMS320F28335)
 *
 * Interface: SCI-B (GPIO19 = SCIRXDB), 8 data bits, no parity, 1 stop bit, at
 * board.speed_baud (AMB_BOARD_SPEED_BRR_*). The motor controller sends, at least every
 * board.speed_timeout / 2, a frame of 7 bytes:
 *
 *     0xA5 0x5A  w0 w1 w2 w3  crc
 *
 * w = the rotor speed in mrad/s, int32 little endian (w0 lowest), signed (the controller
 * clamps it to [0, speed.max] and flags AMB_FLAG_SPEED_RANGE); crc = CRC-8 (polynomial 0x07,
 * initial value 0, no reflection: CRC-8/SMBUS) of w0..w3. A frame with a wrong CRC, or bytes
 * out of sync, is dropped and the receiver hunts for 0xA5 0x5A again.
 *
 * The background loop polls the receive FIFO (amb_speed_poll); the control ISR takes the
 * newest complete value once per period (amb_speed_isr). The value is held between frames:
 * after AMB_BOARD_SPEED_TIMEOUT periods without a valid frame it is still held (a magnetic
 * bearing rotor's speed changes slowly, and the gain schedule is valid at every speed) but
 * flagged stale in amb_fw_status.speed_stale for the supervisor.
 */
#ifndef AMB_SPEED_H
#define AMB_SPEED_H

#include <stdint.h>

/* Receiver statistics (wrap around). */
typedef struct {
    uint16_t frames; /* valid frames */
    uint16_t errors; /* dropped frames, SCI receive errors and FIFO overflows */
} amb_speed_stats_t;

extern volatile amb_speed_stats_t amb_speed_stats;

/* SCI-B set-up; the receiver starts hunting for a frame. Interrupts disabled. */
void amb_speed_init(void);

/* Background loop: move every received byte through the frame parser. */
void amb_speed_poll(void);

/* One received byte (the SCIRXBUF word: data in bits 7..0, FIFO framing and parity errors
 * in bits 15, 14). A completed valid frame becomes the newest speed. */
void amb_speed_byte(uint16_t rx);

/* Control ISR, once per period: the held speed [mrad/s] (0 until the first frame: the
 * schedule starts at standstill); *stale = 1 while no valid frame has arrived for
 * AMB_BOARD_SPEED_TIMEOUT periods, counted from start-up or from the last frame. */
int32_t amb_speed_isr(uint16_t *stale);

#endif /* AMB_SPEED_H */
