/*
 * amb_speed.c - the speed frames of the motor controller on SCI-B (see amb_speed.h)
 *
 * Hand-written, the same for every design. The parser runs in the background loop; the only
 * data shared with the control ISR is the newest value and its "fresh" mark, written with
 * interrupts disabled (DINT/EINT) so that the ISR never sees half of a 32-bit value.
 */
#include "amb_speed.h"

#include "DSP2833x_Device.h"
#include "amb_board.h"

#ifdef __TMS320C28XX__
#pragma CODE_SECTION(amb_speed_isr, "ramfuncs")
#endif

#define AMB_SPEED_SYNC1 0x00A5u
#define AMB_SPEED_SYNC2 0x005Au
#define AMB_SPEED_POLY 0x0007u
/* SCIRXBUF: FIFO framing error (bit 15) and parity error (bit 14) of this word. */
#define AMB_SPEED_RX_ERRORS 0xC000u

/* Parser states: hunting for SYNC1, expecting SYNC2, payload bytes 0..3, CRC. */
enum { AMB_SPEED_HUNT = 0, AMB_SPEED_SYNC = 1, AMB_SPEED_DATA = 2, AMB_SPEED_CRC = 6 };

typedef struct {
    uint16_t state;   /* AMB_SPEED_* or the payload byte expected (2..5) */
    uint16_t crc;     /* CRC-8 of the payload so far */
    uint16_t data[4]; /* payload bytes w0..w3 */
} amb_speed_parser_t;

static amb_speed_parser_t amb_parser;

/* Shared with the ISR (written with interrupts disabled). */
static volatile int32_t amb_speed_value;
static volatile uint16_t amb_speed_fresh;

/* ISR-only: the held value and the periods since the last fresh one. */
static int32_t amb_speed_held;
static uint16_t amb_speed_age;

volatile amb_speed_stats_t amb_speed_stats;

/* CRC-8, polynomial x^8 + x^2 + x + 1, MSB first (CRC-8/SMBUS), one byte. */
static uint16_t amb_crc8(uint16_t crc, uint16_t byte)
{
    uint16_t c = (uint16_t)((crc ^ byte) & 0x00FFu);
    uint16_t k;
    for (k = 0u; k < 8u; k++) {
        const uint16_t msb = (uint16_t)(c & 0x0080u);
        c = (uint16_t)(((uint32_t)c << 1) & 0x00FFUL);
        c = (msb != 0u) ? (uint16_t)(c ^ AMB_SPEED_POLY) : c;
    }
    return c;
}

/* The payload as int32: little endian, two's complement, without an implementation-defined
 * unsigned -> signed conversion (C99 6.3.1.3). */
static int32_t amb_speed_decode(const uint16_t d[4])
{
    const uint32_t u = (uint32_t)d[0] | ((uint32_t)d[1] << 8) | ((uint32_t)d[2] << 16)
                       | ((uint32_t)d[3] << 24);
    const uint32_t neg = 0xFFFFFFFFUL - u; /* -w - 1 for a negative w, in [0, 2^31 - 1] */
    return (u <= 0x7FFFFFFFUL) ? (int32_t)u : (-(int32_t)neg - 1);
}

static void amb_speed_publish(int32_t w)
{
    DINT;
    amb_speed_value = w;
    amb_speed_fresh = 1u;
    EINT;
    amb_speed_stats.frames = (uint16_t)(amb_speed_stats.frames + 1u);
}

static void amb_speed_drop(void)
{
    amb_parser.state = AMB_SPEED_HUNT;
    amb_speed_stats.errors = (uint16_t)(amb_speed_stats.errors + 1u);
}

void amb_speed_byte(uint16_t rx)
{
    const uint16_t b = (uint16_t)(rx & 0x00FFu);
    if ((rx & AMB_SPEED_RX_ERRORS) != 0u) {
        amb_speed_drop();
        return;
    }
    switch (amb_parser.state) {
    case AMB_SPEED_HUNT:
        amb_parser.state = (b == AMB_SPEED_SYNC1) ? AMB_SPEED_SYNC : AMB_SPEED_HUNT;
        break;
    case AMB_SPEED_SYNC:
        if (b == AMB_SPEED_SYNC2) {
            amb_parser.state = AMB_SPEED_DATA;
            amb_parser.crc = 0u;
        } else {
            amb_parser.state = (b == AMB_SPEED_SYNC1) ? AMB_SPEED_SYNC : AMB_SPEED_HUNT;
        }
        break;
    case AMB_SPEED_CRC:
        if (b == amb_parser.crc) {
            amb_speed_publish(amb_speed_decode(amb_parser.data));
            amb_parser.state = AMB_SPEED_HUNT;
        } else {
            amb_speed_drop();
        }
        break;
    default: /* payload byte state - AMB_SPEED_DATA */
        amb_parser.data[amb_parser.state - AMB_SPEED_DATA] = b;
        amb_parser.crc = amb_crc8(amb_parser.crc, b);
        amb_parser.state = (uint16_t)(amb_parser.state + 1u);
        break;
    }
}

void amb_speed_init(void)
{
    amb_parser.state = AMB_SPEED_HUNT;
    amb_parser.crc = 0u;
    amb_speed_value = 0;
    amb_speed_fresh = 0u;
    amb_speed_held = 0;
    amb_speed_age = 0u;
    amb_speed_stats.frames = 0u;
    amb_speed_stats.errors = 0u;

    EALLOW;
    SysCtrlRegs.PCLKCR0.bit.SCIBENCLK = 1u;
    EDIS;
    /* SPRUFZ5A: hold the SCI in reset (SWRESET = 0) while it is configured */
    ScibRegs.SCICTL1.all = 0x0000u;
    ScibRegs.SCICCR.all = 0x0007u;  /* 1 stop bit, no parity, 8 data bits, idle-line mode */
    ScibRegs.SCICTL2.all = 0x0000u; /* no SCI interrupts: the background loop polls */
    ScibRegs.SCIHBAUD = AMB_BOARD_SPEED_BRR_HI;
    ScibRegs.SCILBAUD = AMB_BOARD_SPEED_BRR_LO;
    ScibRegs.SCIFFTX.all = 0xC000u; /* SCIRST = 1, SCIFFENA = 1: FIFOs on; TX FIFO in reset */
    ScibRegs.SCIFFRX.all = 0x4000u; /* RX FIFO held in reset, overflow flag cleared */
    ScibRegs.SCIFFCT.all = 0x0000u;
    ScibRegs.SCICTL1.all = 0x0021u; /* SWRESET = 1, RXENA = 1: receive only */
    ScibRegs.SCIFFRX.bit.RXFIFORESET = 1u;
}

void amb_speed_poll(void)
{
    while (ScibRegs.SCIFFRX.bit.RXFFST != 0u) {
        amb_speed_byte(ScibRegs.SCIRXBUF.all);
    }
    if (ScibRegs.SCIFFRX.bit.RXFFOVF != 0u) { /* bytes were lost: the frame is broken */
        ScibRegs.SCIFFRX.bit.RXFFOVRCLR = 1u;
        amb_speed_drop();
    }
    if (ScibRegs.SCIRXST.bit.RXERROR != 0u) { /* break or overrun: a software reset clears it */
        ScibRegs.SCICTL1.bit.SWRESET = 0u;
        ScibRegs.SCICTL1.bit.SWRESET = 1u;
        amb_speed_drop();
    }
}

int32_t amb_speed_isr(uint16_t *stale)
{
    /* interrupts are disabled inside the ISR: value and mark are read together */
    if (amb_speed_fresh != 0u) {
        amb_speed_held = amb_speed_value;
        amb_speed_fresh = 0u;
        amb_speed_age = 0u;
    } else if (amb_speed_age < AMB_BOARD_SPEED_TIMEOUT) {
        amb_speed_age = (uint16_t)(amb_speed_age + 1u);
    } else {
        /* stays at the timeout until the next frame */
    }
    *stale = (amb_speed_age >= AMB_BOARD_SPEED_TIMEOUT) ? 1u : 0u;
    return amb_speed_held;
}
