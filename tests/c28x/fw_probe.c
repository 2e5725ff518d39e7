/* Host test access to the stub register files (tests/c28x/DSP2833x_Device.h) for
 * tests/test_firmware.py: set what the hardware would set, read what the shell wrote. */
#include <stdint.h>

#include "DSP2833x_Device.h"

void probe_set_adc(const uint16_t r[8]);
void probe_set_gpadat(uint32_t v);
void probe_get_refs(uint16_t out[4]);
void probe_get_pwm(uint16_t out[16]);
uint16_t probe_wdkey(void);
uint16_t probe_pieack(void);
uint16_t probe_rst_seq1(void);
void probe_clear(void);

void probe_set_adc(const uint16_t r[8])
{
    AdcMirror.ADCRESULT0 = r[0];
    AdcMirror.ADCRESULT1 = r[1];
    AdcMirror.ADCRESULT2 = r[2];
    AdcMirror.ADCRESULT3 = r[3];
    AdcMirror.ADCRESULT4 = r[4];
    AdcMirror.ADCRESULT5 = r[5];
    AdcMirror.ADCRESULT6 = r[6];
    AdcMirror.ADCRESULT7 = r[7];
}

void probe_set_gpadat(uint32_t v)
{
    GpioDataRegs.GPADAT.all = v;
}

void probe_get_refs(uint16_t out[4])
{
    out[0] = EPwm2Regs.CMPA.half.CMPA;
    out[1] = EPwm2Regs.CMPB;
    out[2] = EPwm3Regs.CMPA.half.CMPA;
    out[3] = EPwm3Regs.CMPB;
}

/* ePWM1 TBPRD, CTRMODE, SYNCOSEL, SOCAEN, SOCASEL, SOCAPRD; ePWM2 and ePWM3 TBPRD, CTRMODE,
 * PHSEN, AQ CAU, CAD; TBCLKSYNC. */
void probe_get_pwm(uint16_t out[16])
{
    out[0] = EPwm1Regs.TBPRD;
    out[1] = EPwm1Regs.TBCTL.bit.CTRMODE;
    out[2] = EPwm1Regs.TBCTL.bit.SYNCOSEL;
    out[3] = EPwm1Regs.ETSEL.bit.SOCAEN;
    out[4] = EPwm1Regs.ETSEL.bit.SOCASEL;
    out[5] = EPwm1Regs.ETPS.bit.SOCAPRD;
    out[6] = EPwm2Regs.TBPRD;
    out[7] = EPwm2Regs.TBCTL.bit.CTRMODE;
    out[8] = EPwm2Regs.TBCTL.bit.PHSEN;
    out[9] = EPwm2Regs.AQCTLA.bit.CAU;
    out[10] = EPwm2Regs.AQCTLA.bit.CAD;
    out[11] = EPwm3Regs.TBPRD;
    out[12] = EPwm3Regs.TBCTL.bit.CTRMODE;
    out[13] = EPwm3Regs.AQCTLB.bit.CBU;
    out[14] = EPwm3Regs.AQCTLB.bit.CBD;
    out[15] = SysCtrlRegs.PCLKCR0.bit.TBCLKSYNC;
}

uint16_t probe_wdkey(void)
{
    return SysCtrlRegs.WDKEY;
}

uint16_t probe_pieack(void)
{
    return PieCtrlRegs.PIEACK.all;
}

uint16_t probe_rst_seq1(void)
{
    return AdcRegs.ADCTRL2.bit.RST_SEQ1;
}

void probe_clear(void)
{
    SysCtrlRegs.WDKEY = 0u;
    PieCtrlRegs.PIEACK.all = 0u;
    AdcRegs.ADCTRL2.bit.RST_SEQ1 = 0u;
}
