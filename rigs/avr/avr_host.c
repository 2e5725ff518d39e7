/* Host side of the AVR bit-exact test and bench: runs rigs/avr/avr_main.c under simavr.
 *
 * usage: avr_host MCU FREQ_HZ ELF IN OUT CYCLES [MAX_CYCLES]
 *   IN      records of AVR_IN_BYTES bytes: ctrl (uint16 LE) followed by amb_input_t as the AVR
 *           lays it out (pos[4], cur[4] int32 LE, omega int32 LE, amp_fault uint16 LE)
 *   OUT     written: one amb_output_t per step (i_ref[4] int32 LE, mode, flags uint16 LE)
 *   CYCLES  written: one uint32 LE per step, the simulated cycles from the write that opens
 *           the amb_step call to the write that closes it (avr->cycle, exact)
 *   stdout  what the AVR program prints on its UART0, then one line "cycles N" (the whole run)
 *
 * The AVR program talks to this runner through the general-purpose I/O register GPIOR0: a
 * write of a command byte is intercepted here while the AVR instruction executes, so the
 * exchange is synchronous and costs the AVR one OUT instruction. The mailbox is a struct in
 * the AVR's SRAM whose address the program announces first (GPIOR2:GPIOR1).
 *
 * Exit status: 0 the AVR program ended (sleep with interrupts disabled), 1 it crashed or the
 * protocol was violated, 2 usage or I/O error, 3 MAX_CYCLES exceeded.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"
#include "avr_uart.h"

/* The protocol; the same numbers are in avr_main.c. */
#define CMD_HELLO 0x01u
#define CMD_NEXT 0x02u
#define CMD_T0 0x03u
#define CMD_T1 0x04u
#define CMD_OUT 0x05u
#define CTRL_END 0x8000u

#define AVR_IN_BYTES 44u  /* ctrl 2 + amb_input_t 42 */
#define AVR_OUT_BYTES 20u /* amb_output_t 20 */

/* Data-space addresses of GPIOR0..2 on the ATmega164/324/644/1284 and 640/1280/2560
 * (I/O 0x1E, 0x2A, 0x2B plus the 0x20 offset of the I/O space). */
#define GPIOR0_ADDR 0x3Eu
#define GPIOR1_ADDR 0x4Au
#define GPIOR2_ADDR 0x4Bu

typedef struct {
    FILE *in;
    FILE *out;
    FILE *cycles;
    uint16_t mbox;
    int hello;
    int error;
    avr_cycle_count_t t0;
    unsigned long steps;
} host_t;

static void port_write(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    host_t *h = (host_t *)param;
    uint8_t rec[AVR_IN_BYTES];
    avr->data[addr] = v;
    if (v == CMD_HELLO) {
        h->mbox = (uint16_t)(avr->data[GPIOR1_ADDR] | (avr->data[GPIOR2_ADDR] << 8));
        h->hello = 1;
        return;
    }
    if (!h->hello || (uint32_t)h->mbox + AVR_IN_BYTES + AVR_OUT_BYTES > avr->ramend + 1u) {
        h->error = 1;
        return;
    }
    switch (v) {
    case CMD_NEXT:
        if (fread(rec, 1, AVR_IN_BYTES, h->in) != AVR_IN_BYTES) {
            memset(rec, 0, sizeof rec);
            rec[0] = (uint8_t)(CTRL_END & 0xFFu);
            rec[1] = (uint8_t)(CTRL_END >> 8);
        }
        memcpy(&avr->data[h->mbox], rec, AVR_IN_BYTES);
        break;
    case CMD_T0:
        h->t0 = avr->cycle;
        break;
    case CMD_T1: {
        const uint32_t n = (uint32_t)(avr->cycle - h->t0);
        const uint8_t le[4] = {(uint8_t)n, (uint8_t)(n >> 8), (uint8_t)(n >> 16),
                               (uint8_t)(n >> 24)};
        if (fwrite(le, 1, 4, h->cycles) != 4) {
            h->error = 1;
        }
        break;
    }
    case CMD_OUT:
        if (fwrite(&avr->data[h->mbox + AVR_IN_BYTES], 1, AVR_OUT_BYTES, h->out)
            != AVR_OUT_BYTES) {
            h->error = 1;
        }
        h->steps++;
        break;
    default:
        h->error = 1;
        break;
    }
}

static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    fputc((int)(value & 0xFFu), stdout);
}

int main(int argc, char **argv)
{
    elf_firmware_t fw;
    avr_t *avr;
    host_t h;
    uint32_t flags = 0;
    unsigned long long max_cycles = 4000000000ULL;
    int state;

    if (argc < 7) {
        fprintf(stderr, "usage: %s MCU FREQ_HZ ELF IN OUT CYCLES [MAX_CYCLES]\n", argv[0]);
        return 2;
    }
    if (argc > 7) {
        max_cycles = strtoull(argv[7], NULL, 10);
    }
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[3], &fw) != 0) {
        fprintf(stderr, "%s: cannot read the ELF file\n", argv[3]);
        return 2;
    }
    snprintf(fw.mmcu, sizeof fw.mmcu, "%s", argv[1]);
    fw.frequency = (uint32_t)strtoul(argv[2], NULL, 10);
    avr = avr_make_mcu_by_name(fw.mmcu);
    if (avr == NULL) {
        fprintf(stderr, "%s: unknown MCU\n", fw.mmcu);
        return 2;
    }
    avr_init(avr);
    avr_load_firmware(avr, &fw);

    memset(&h, 0, sizeof h);
    h.in = fopen(argv[4], "rb");
    h.out = fopen(argv[5], "wb");
    h.cycles = fopen(argv[6], "wb");
    if (h.in == NULL || h.out == NULL || h.cycles == NULL) {
        perror("avr_host");
        return 2;
    }
    avr_register_io_write(avr, GPIOR0_ADDR, port_write, &h);
    /* UART0 bytes go to stdout as they are, not through simavr's line-buffered console. */
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            uart_out, NULL);

    do {
        state = avr_run(avr);
    } while (state != cpu_Done && state != cpu_Crashed && !h.error
             && avr->cycle < max_cycles);

    fflush(stdout);
    printf("cycles %llu\n", (unsigned long long)avr->cycle);
    fclose(h.in);
    if (fclose(h.out) != 0 || fclose(h.cycles) != 0) {
        perror("avr_host");
        return 2;
    }
    if (h.error || state == cpu_Crashed) {
        fprintf(stderr, "avr_host: %s after %lu steps\n",
                h.error ? "protocol error" : "the AVR program crashed", h.steps);
        return 1;
    }
    if (state != cpu_Done) {
        fprintf(stderr, "avr_host: more than %llu cycles\n", max_cycles);
        return 3;
    }
    return 0;
}
