/*
 * F28335_amb.cmd - memory map of the AMB firmware on the TMS320F28335 (boot to flash)
 *
 * Hand-written, the same for every design. COFF ABI (cl2000 --abi=coffabi): C symbols carry a
 * leading underscore here. Link it together with C2000Ware's DSP2833x_Headers_nonBIOS.cmd,
 * which places the peripheral register files (AdcRegs, EPwm1Regs, ... PieVectTable).
 * Addresses: SPRS439 (F28335 memory map), lengths in 16-bit words.
 *
 *   codestart   the boot ROM's flash entry 0x33FFF6 (amb_codestart.asm: watchdog off, .ebss
 *               zeroed through _AmbEbssStart / _AmbEbssSize, LB to c_int00)
 *   ramfuncs    loaded into flash D, copied to L0/L1 by main(): the control ISR, amb_step
 *               and everything it calls (#pragma CODE_SECTION in the generated and the
 *               shell's sources), the flash wait-state set-up, and the run-time library's
 *               64-bit helpers should the ISR ever call one (cl2000 calls LL$$CMP/ULL$$CMP of
 *               ll_cmp28 for a 64-bit compare and LL$$MPY of ll_mpy28 for a 64x64 product,
 *               SPRU514; 64-bit shifts and 32x32->64 products are inline ASR64/LSL64 and
 *               IMPYL/QMPYL, SPRU430). The generated ISR calls none: check the map file for
 *               LL$$ symbols.
 *   amb_tables  the generated gain tables and scheduler thresholds (#pragma DATA_SECTION in
 *               amb_tables.c; the notch's gains amb_nf_t in amb_controller.c), loaded into
 *               flash B and copied to L4-L7 by main(): up to the tables' budget of 8192 words
 *               (amb-codegen refuses larger tables) beside .ebss,
 *               so that neither shares L2/L3's 8192 words with .econst
 *   .econst     the constants (gain-table descriptors, coil lists, board calibration) and
 *               the compiler's switch jump tables (.switch, should cl2000 build one for a
 *               switch of the ISR): loaded into flash A and copied to L2/L3 by main(), so
 *               that the ISR reads nothing from flash (5 wait states at 150 MHz, SPRS439)
 *   amb_noinit  the event log and the fault snapshot (amb_log.c, #pragma DATA_SECTION), in
 *               L2/L3 beside .econst: not in .ebss (which amb_codestart.asm zeroes), without
 *               an initializer (no .cinit record under the COFF ABI) and NOLOAD, so that a
 *               watchdog reset leaves it as it was; amb_log_boot validates it (check words,
 *               magic word and CRC-16). 4,881 words of L2/L3's 8,192.
 */

MEMORY
{
PAGE 0 :    /* program */
    RAML0L1     : origin = 0x008000, length = 0x002000    /* SARAM L0 + L1, ramfuncs run here */
    FLASHH      : origin = 0x300000, length = 0x008000
    FLASHG      : origin = 0x308000, length = 0x008000
    FLASHF      : origin = 0x310000, length = 0x008000
    FLASHE      : origin = 0x318000, length = 0x008000
    FLASHD      : origin = 0x320000, length = 0x008000    /* ramfuncs' load image */
    FLASHC      : origin = 0x328000, length = 0x008000
    FLASHB      : origin = 0x330000, length = 0x008000    /* amb_tables' load image */
    FLASHA      : origin = 0x338000, length = 0x007F80    /* code, .cinit, .econst's load image */
    CSM_RSVD    : origin = 0x33FF80, length = 0x000076    /* program with 0x0000 when the CSM is used */
    BEGIN       : origin = 0x33FFF6, length = 0x000002    /* boot to flash jumps here */
    CSM_PWL     : origin = 0x33FFF8, length = 0x000008    /* code security passwords (left erased) */
    RESET       : origin = 0x3FFFC0, length = 0x000002    /* boot ROM's reset vector */

PAGE 1 :    /* data */
    BOOT_RSVD   : origin = 0x000000, length = 0x000050    /* boot ROM stack */
    RAMM0       : origin = 0x000050, length = 0x0003B0
    RAMM1       : origin = 0x000400, length = 0x000400    /* stack */
    RAML2L3     : origin = 0x00A000, length = 0x002000    /* .econst runs here */
    RAML4L7     : origin = 0x00C000, length = 0x004000    /* amb_tables run here; .ebss (DMA-accessible) */
}

SECTIONS
{
    codestart   : > BEGIN,      PAGE = 0
    ramfuncs    : {
                      *(ramfuncs)
                      -l rts2800_fpu32.lib<ll_cmp28*, ll_mpy28*> (.text)
                  }
                  LOAD = FLASHD,
                  RUN = RAML0L1,
                  LOAD_START(_RamfuncsLoadStart),
                  LOAD_SIZE(_RamfuncsLoadSize),
                  RUN_START(_RamfuncsRunStart),
                  PAGE = 0
    .text       : > FLASHA,     PAGE = 0
    .cinit      : > FLASHA,     PAGE = 0
    .pinit      : > FLASHA,     PAGE = 0
    .econst     : {
                      *(.econst)
                      *(.switch)    /* the jump tables of switch statements, read by the ISR */
                  }
                  LOAD = FLASHA, PAGE = 0,
                  RUN = RAML2L3, PAGE = 1,
                  LOAD_START(_EconstLoadStart),
                  LOAD_SIZE(_EconstLoadSize),
                  RUN_START(_EconstRunStart)
    amb_tables  : LOAD = FLASHB, PAGE = 0,
                  RUN = RAML4L7, PAGE = 1,
                  LOAD_START(_TablesLoadStart),
                  LOAD_SIZE(_TablesLoadSize),
                  RUN_START(_TablesRunStart)
    .stack      : > RAMM1,      PAGE = 1
    .ebss       : > RAML4L7,    PAGE = 1,
                  START(_AmbEbssStart),     /* amb_codestart.asm zeroes .ebss */
                  SIZE(_AmbEbssSize)
    amb_noinit  : > RAML2L3,    PAGE = 1, TYPE = NOLOAD   /* amb_log.c: survives a reset */
    .esysmem    : > RAMM0,      PAGE = 1
    .reset      : > RESET,      PAGE = 0, TYPE = DSECT    /* the boot ROM owns the reset vector */
}

/* TI's ADC calibration routine in the reserved OTP (SPRU812A, ADC_cal), called by
 * amb_hal_init_adc(). */
_ADC_cal = 0x380080;
