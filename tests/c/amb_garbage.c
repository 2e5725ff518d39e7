/*
 * amb_step from any RAM content: includes the generated amb_controller.c (for its static
 * state amb_st), fills that state with pseudo-random bytes for each trial, then runs periods
 * without amb_init and prints every output. Built with the sanitizers by test_c_garbage.py.
 *
 * argv: trials, periods, seed; each period's inputs: pos = (k * 1000, -k * 500, 250, 0) nm,
 * cur 0, omega 500 rad/s, amp_fault 0, speed_ok 1, command 0.
 * Output per period: "t k i0 i1 i2 i3 mode flags".
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "amb_controller.c"

int main(int argc, char **argv)
{
    const long trials = (argc > 1) ? strtol(argv[1], NULL, 10) : 1;
    const long periods = (argc > 2) ? strtol(argv[2], NULL, 10) : 1;
    unsigned long x = (argc > 3) ? strtoul(argv[3], NULL, 10) : 1UL;
    long t;
    for (t = 0; t < trials; t++) {
        unsigned char *p = (unsigned char *)&amb_st;
        size_t i;
        long k;
        for (i = 0; i < sizeof amb_st; i++) {
            x = x * 1103515245UL + 12345UL; /* an LCG: any byte pattern */
            p[i] = (unsigned char)(x >> 16);
        }
        for (k = 0; k < periods; k++) {
            amb_input_t in;
            amb_output_t out;
            memset(&in, 0, sizeof in);
            in.pos[0] = (int32_t)(k * 1000);
            in.pos[1] = (int32_t)(-k * 500);
            in.pos[2] = 250;
            in.omega = 500000;
            in.speed_ok = 1u;
            amb_step(&in, &out);
            printf("%ld %ld %ld %ld %ld %ld %u %u\n", t, k, (long)out.i_ref[0], (long)out.i_ref[1],
                   (long)out.i_ref[2], (long)out.i_ref[3], (unsigned)out.mode, (unsigned)out.flags);
        }
    }
    return 0;
}
