/* Host definitions of the register files and intrinsics that tests/c28x/DSP2833x_Device.h
 * declares: plain memory, and recorders of EALLOW/EDIS and DINT/EINT that the tests read
 * through ctypes. Never used for the target. */
#include <stdint.h>

#include "DSP2833x_Device.h"

volatile unsigned int IFR;
volatile unsigned int IER;
volatile struct SYS_CTRL_REGS SysCtrlRegs;
volatile struct FLASH_REGS FlashRegs;
volatile struct PIE_CTRL_REGS PieCtrlRegs;
struct PIE_VECT_TABLE PieVectTable;
volatile struct CPUTIMER_REGS CpuTimer0Regs;
volatile struct CPUTIMER_REGS CpuTimer2Regs;
volatile struct GPIO_CTRL_REGS GpioCtrlRegs;
volatile struct GPIO_DATA_REGS GpioDataRegs;
volatile struct ADC_REGS AdcRegs;
volatile struct ADC_RESULT_MIRROR_REGS AdcMirror;
volatile struct EPWM_REGS EPwm1Regs;
volatile struct EPWM_REGS EPwm2Regs;
volatile struct EPWM_REGS EPwm3Regs;
volatile struct SCI_REGS ScibRegs;

/* The linker symbols of the ramfuncs section (F28335_amb.cmd on the target). */
uint16_t RamfuncsLoadStart;
uint16_t RamfuncsLoadSize;
uint16_t RamfuncsRunStart;
/* ... and of .econst and amb_tables (LOAD in flash, RUN in L2/L3). */
uint16_t EconstLoadStart;
uint16_t EconstLoadSize;
uint16_t EconstRunStart;
uint16_t TablesLoadStart;
uint16_t TablesLoadSize;
uint16_t TablesRunStart;

/* Recorders: EALLOW depth (1 while protected registers are writable), misuse count
 * (EALLOW inside EALLOW, EDIS without EALLOW), interrupt mask state and ESTOP0 count. */
int32_t c28x_eallow_depth;
int32_t c28x_eallow_misuse;
int32_t c28x_eallow_count;
int32_t c28x_ints_disabled;
int32_t c28x_estop0_count;
int32_t c28x_adc_cal_count;

void c28x_stub_eallow(void)
{
    c28x_eallow_misuse += (c28x_eallow_depth != 0) ? 1 : 0;
    c28x_eallow_depth = 1;
    c28x_eallow_count += 1;
}

void c28x_stub_edis(void)
{
    c28x_eallow_misuse += (c28x_eallow_depth != 1) ? 1 : 0;
    c28x_eallow_depth = 0;
}

void c28x_stub_dint(void)
{
    c28x_ints_disabled = 1;
}

void c28x_stub_eint(void)
{
    c28x_ints_disabled = 0;
}

void c28x_stub_estop0(void)
{
    c28x_estop0_count += 1;
}

void ADC_cal(void);
void ADC_cal(void)
{
    c28x_adc_cal_count += 1;
}
