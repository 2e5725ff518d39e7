/* Compiled with the generated controller for the 16-bit-int targets (clang --target=msp430,
 * --target=avr, C11): the target really has the C28x's integer widths, and the generated
 * header's own _Static_asserts (exact-width types) hold there. */
#include <limits.h>
#include <stdint.h>

#include "amb_controller.h"

_Static_assert(sizeof(int) * CHAR_BIT == 16, "int is 16 bit, as on the C28x");
_Static_assert(sizeof(long) * CHAR_BIT == 32, "long is 32 bit, as on the C28x");
_Static_assert(sizeof(long long) * CHAR_BIT == 64, "long long is 64 bit, as on the C28x");
_Static_assert(INT_MAX == 32767 && UINT_MAX == 65535u, "int arithmetic wraps at 16 bit");
_Static_assert(sizeof(int32_t) * CHAR_BIT == 32 && sizeof(int64_t) * CHAR_BIT == 64,
               "the law's int32 signals and int64 products");
_Static_assert((int32_t)-1 >> 1 == (int32_t)-1, "signed right shift is arithmetic");
_Static_assert(AMB_API_VERSION == 1u, "the API this test was written for");

/* One use of each API type, so that the declarations are checked as used. */
void target_widths_use(const amb_input_t *in, amb_output_t *out);
void target_widths_use(const amb_input_t *in, amb_output_t *out)
{
    amb_step(in, out);
}
