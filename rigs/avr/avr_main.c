/* AVR side of the bit-exact test and bench: the generated controller on a 16-bit-int machine.
 *
 * avr-gcc has int 16 bit, long 32, long long 64 (like cl2000 for the C28x) and char 8 bit
 * (unlike it). The program asks the host runner (rigs/avr/avr_host.c) for one input record
 * at a time through GPIOR0, steps the controller, hands the output back, and keeps a CRC-32
 * over every output record, which it prints on UART0 at the end:
 *
 *     AMB-AVR steps=N crc32=XXXXXXXX
 *
 * The commands and the mailbox layout are the runner's (see there). The cycle stamps CMD_T0
 * and CMD_T1 enclose exactly one amb_step call.
 */
#include <stddef.h>
#include <stdint.h>

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

#include "amb_controller.h"

#define CMD_HELLO 0x01u
#define CMD_NEXT 0x02u
#define CMD_T0 0x03u
#define CMD_T1 0x04u
#define CMD_OUT 0x05u

#define CTRL_INIT 0x0001u /* amb_init before this record */
#define CTRL_STEP 0x0002u /* one amb_step with this record's inputs */
#define CTRL_END 0x8000u  /* no more input */

/* The layout the runner copies byte for byte (AVR: no padding, little endian). */
typedef struct {
    uint16_t ctrl;
    amb_input_t in;
    amb_output_t out;
} avr_port_t;

_Static_assert(sizeof(int) == 2 && sizeof(long) == 4 && sizeof(long long) == 8,
               "avr-gcc: int 16, long 32, long long 64 bit");
_Static_assert(offsetof(avr_port_t, in) == 2 && sizeof(amb_input_t) == 42,
               "mailbox input layout (avr_host.c AVR_IN_BYTES = 44)");
_Static_assert(offsetof(avr_port_t, out) == 44 && sizeof(amb_output_t) == 20,
               "mailbox output layout (avr_host.c AVR_OUT_BYTES = 20)");

static avr_port_t port;

/* A command to the runner; the runner reads or writes `port` during this instruction, so the
 * compiler must not keep any of it in registers across the call. */
static void command(uint8_t cmd)
{
    GPIOR0 = cmd;
    __asm__ __volatile__("" ::: "memory");
}

static uint32_t crc32_update(uint32_t crc, const uint8_t *p, uint16_t n)
{
    uint16_t k;
    uint8_t b;
    for (k = 0u; k < n; k++) {
        crc ^= p[k];
        for (b = 0u; b < 8u; b++) {
            crc = (crc >> 1) ^ ((crc & 1u) ? UINT32_C(0xEDB88320) : UINT32_C(0));
        }
    }
    return crc;
}

static void uart_put(char c)
{
    while ((UCSR0A & (1u << UDRE0)) == 0u) {
    }
    UDR0 = (uint8_t)c;
}

static void uart_text(const char *s)
{
    while (*s != '\0') {
        uart_put(*s++);
    }
}

static void uart_hex32(uint32_t v)
{
    static const char digits[] = "0123456789ABCDEF";
    uint8_t k;
    for (k = 0u; k < 8u; k++) {
        uart_put(digits[(v >> (28u - 4u * k)) & 0xFu]);
    }
}

static void uart_dec32(uint32_t v)
{
    char buf[10];
    uint8_t n = 0u;
    do {
        buf[n++] = (char)('0' + (char)(v % 10u));
        v /= 10u;
    } while (v != 0u);
    while (n > 0u) {
        uart_put(buf[--n]);
    }
}

int main(void)
{
    const uint16_t addr = (uint16_t)(uintptr_t)&port;
    uint32_t crc = UINT32_C(0xFFFFFFFF);
    uint32_t steps = 0u;

    UBRR0 = 1u; /* 1 Mbit/s at 16 MHz with U2X: only the simulated UART listens */
    UCSR0A = (uint8_t)(1u << U2X0);
    UCSR0B = (uint8_t)(1u << TXEN0);
    GPIOR1 = (uint8_t)(addr & 0xFFu);
    GPIOR2 = (uint8_t)(addr >> 8);
    command(CMD_HELLO);

    amb_init();
    for (;;) {
        command(CMD_NEXT);
        if ((port.ctrl & CTRL_END) != 0u) {
            break;
        }
        if ((port.ctrl & CTRL_INIT) != 0u) {
            amb_init();
        }
        if ((port.ctrl & CTRL_STEP) != 0u) {
            command(CMD_T0);
            amb_step(&port.in, &port.out);
            command(CMD_T1);
            crc = crc32_update(crc, (const uint8_t *)&port.out, (uint16_t)sizeof port.out);
            steps++;
            command(CMD_OUT);
        }
    }
    uart_text("AMB-AVR steps=");
    uart_dec32(steps);
    uart_text(" crc32=");
    uart_hex32(crc ^ UINT32_C(0xFFFFFFFF));
    uart_put('\n');
    while ((UCSR0A & (1u << TXC0)) == 0u) {
    }
    cli();
    sleep_cpu(); /* simavr ends the run: sleeping with interrupts disabled */
    return 0;
}
