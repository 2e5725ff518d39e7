; amb_codestart.asm - flash entry point of the AMB firmware (TMS320F28335)
;
; Hand-written, the same for every design. In "boot to flash" mode the boot ROM jumps to
; 0x33FFF6 (section codestart, F28335_amb.cmd), which has room for one long branch. The
; watchdog is switched off before the C run-time start-up c_int00, so that a long .cinit
; cannot time it out; main() configures it again (SPRUFB0, WDCR; SPRU513 for the syntax).
;
; Then .ebss is zeroed: under the COFF ABI the C start-up only copies the initial values of
; .cinit and leaves every other variable with whatever the RAM held (SPRU514, "Initializing
; static and global variables"), after a watchdog reset the last run's values. Zeroed, every
; variable without an initializer starts at 0 (the shell's state AMB_SHELL_WAIT), and .cinit,
; copied after this, still sets the initialized ones.

        .ref    _c_int00
        .ref    _AmbEbssStart           ; F28335_amb.cmd: START(.ebss)
        .ref    _AmbEbssSize            ; F28335_amb.cmd: SIZE(.ebss), in 16-bit words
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
amb_ebss_clear:
        MOVL    XAR4, #_AmbEbssStart    ; first word of .ebss
        MOVL    XAR5, #_AmbEbssSize     ; AR5 = words to clear (.ebss lies in L4..L7: < 2^16)
        B       amb_ebss_next, UNC
amb_ebss_word:
        MOV     *XAR4++, #0             ; one word to 0
amb_ebss_next:
        BANZ    amb_ebss_word, AR5--    ; AR5 != 0: clear the next word (AR5 counts down)
        LB      _c_int00                ; C run-time start-up (.cinit), then main()
