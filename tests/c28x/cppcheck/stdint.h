/* stdint.h as cl2000 defines it for the C28x (SPRU514: char, short, int 16 bit, long 32,
 * long long 64), for cppcheck with tests/c28x/c28x_platform.xml only. */
#ifndef C28X_STDINT_H
#define C28X_STDINT_H

typedef int int16_t;
typedef unsigned int uint16_t;
typedef long int32_t;
typedef unsigned long uint32_t;
typedef long long int64_t;
typedef unsigned long long uint64_t;
typedef long intptr_t;
typedef unsigned long uintptr_t;

#define INT16_MAX 0x7FFF
#define INT16_MIN (-INT16_MAX - 1)
#define UINT16_MAX 0xFFFFu
#define INT32_MAX 0x7FFFFFFFL
#define INT32_MIN (-INT32_MAX - 1L)
#define UINT32_MAX 0xFFFFFFFFUL
#define INT64_MAX 0x7FFFFFFFFFFFFFFFLL
#define INT64_MIN (-INT64_MAX - 1LL)
#define UINT64_MAX 0xFFFFFFFFFFFFFFFFULL

#define INT16_C(x) x
#define UINT16_C(x) x##u
#define INT32_C(x) x##L
#define UINT32_C(x) x##UL
#define INT64_C(x) x##LL
#define UINT64_C(x) x##ULL

#endif
