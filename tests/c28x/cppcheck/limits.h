/* limits.h of the C28x (SPRU514), for cppcheck with tests/c28x/c28x_platform.xml only. */
#ifndef C28X_LIMITS_H
#define C28X_LIMITS_H
#define CHAR_BIT 16
#define SCHAR_MAX 32767
#define SCHAR_MIN (-32767 - 1)
#define UCHAR_MAX 65535u
#define SHRT_MAX 32767
#define SHRT_MIN (-32767 - 1)
#define USHRT_MAX 65535u
#define INT_MAX 32767
#define INT_MIN (-32767 - 1)
#define UINT_MAX 65535u
#define LONG_MAX 2147483647L
#define LONG_MIN (-2147483647L - 1L)
#define ULONG_MAX 4294967295UL
#endif
