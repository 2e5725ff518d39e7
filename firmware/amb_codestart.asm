; amb_codestart.asm - flash entry point of the AMB firmware (TMS320F28335)
;
; Hand-written, the same for every design. In "boot to flash" mode the boot ROM jumps to
; 0x33FFF6 (section codestart, F28335_amb.cmd), which has room for one long branch. The
; watchdog is switched off before the C run-time start-up c_int00, so that a long .cinit
; cannot time it out; main() configures it again (SPRUFB0, WDCR; SPRU513 for the syntax).

        .ref    _c_int00
        .global code_start

        .sect   "codestart"
code_start:
        LB      amb_wd_disable          ; 2 words: exactly the size of BEGIN

        .text
amb_wd_disable:
        SETC    OBJMODE                 ; C28x object mode
        EALLOW                          ; WDCR is EALLOW-protected
        MOVZ    DP, #7029h >> 6         ; data page of WDCR (0x7029)
        MOV     @7029h, #0068h          ; WDCR: WDDIS = 1, WDCHK = 101
        EDIS
        LB      _c_int00                ; C run-time start-up, then main()
