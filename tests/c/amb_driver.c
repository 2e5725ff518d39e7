/* Host driver of the generated controller, for the sanitizer test and the callgrind bench.
 *
 * usage: amb_driver IN OUT [CUR_PER_IREF]
 *   IN   binary file of records of 11 int64 (native endianness):
 *        ctrl, pos[4], cur[4], omega, amp_fault
 *        ctrl bit 0: call amb_init() before this period;
 *        ctrl bit 1: healthy coils: cur[j] := i_ref[j] of the previous period * CUR_PER_IREF
 *                    (raw units; the given cur values are ignored).
 *   OUT  binary file of records of 6 int64: i_ref[4], mode, flags ("-" or absent: no output).
 * Every value is converted to its field's C type with a cast; the caller keeps it in range.
 * Exit status 0, or 2 on a usage / I/O error.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "amb_controller.h"

#define N_IN 11
#define N_OUT 6

int main(int argc, char **argv)
{
    FILE *fin;
    FILE *fout = NULL;
    double cur_per_iref = 1.0;
    int64_t rec[N_IN];
    int64_t res[N_OUT];
    int32_t last_ref[4] = {0, 0, 0, 0};
    amb_input_t in;
    amb_output_t out;
    unsigned long periods = 0;
    int j;

    if (argc < 3) {
        fprintf(stderr, "usage: %s IN OUT [CUR_PER_IREF]\n", argv[0]);
        return 2;
    }
    fin = fopen(argv[1], "rb");
    if (fin == NULL) {
        perror(argv[1]);
        return 2;
    }
    if (argv[2][0] != '-' || argv[2][1] != '\0') {
        fout = fopen(argv[2], "wb");
        if (fout == NULL) {
            perror(argv[2]);
            return 2;
        }
    }
    if (argc > 3) {
        cur_per_iref = strtod(argv[3], NULL);
    }
    amb_init();
    while (fread(rec, sizeof rec[0], N_IN, fin) == N_IN) {
        if (rec[0] & 1) {
            amb_init();
            for (j = 0; j < 4; ++j) {
                last_ref[j] = 0;
            }
        }
        for (j = 0; j < 4; ++j) {
            in.pos[j] = (int32_t)rec[1 + j];
            if (rec[0] & 2) {
                in.cur[j] = (int32_t)((double)last_ref[j] * cur_per_iref);
            } else {
                in.cur[j] = (int32_t)rec[5 + j];
            }
        }
        in.omega = (int32_t)rec[9];
        in.amp_fault = (uint16_t)rec[10];
        in.speed_ok = 1u; /* the records carry no speed validity: every speed is valid */
        in.command = 0u;  /* nor a command: nothing asked (it was left as the stack had it) */
        amb_step(&in, &out);
        for (j = 0; j < 4; ++j) {
            last_ref[j] = (int32_t)out.i_ref[j];
            res[j] = (int64_t)out.i_ref[j];
        }
        res[4] = (int64_t)out.mode;
        res[5] = (int64_t)out.flags;
        if (fout != NULL && fwrite(res, sizeof res[0], N_OUT, fout) != N_OUT) {
            perror(argv[2]);
            return 2;
        }
        ++periods;
    }
    fclose(fin);
    if (fout != NULL && fclose(fout) != 0) {
        perror(argv[2]);
        return 2;
    }
    fprintf(stderr, "amb_driver: %lu periods\n", periods);
    return 0;
}
