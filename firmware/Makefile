# Makefile - vendor build of the AMB firmware for the TMS320F28335 (TI tools)
#
# Hand-written, the same for every design; amb-codegen copies it into the output folder,
# which then holds every source of the firmware. It needs TI's C2000 code generation tools
# (cl2000, hex2000) and C2000Ware (the F2833x header files); TI distributes both from its
# own site only, so they cannot be installed where amb-codegen is tested.
#
#     make -C DIR CG_TOOL_ROOT=/opt/ti/ti-cgt-c2000_22.6.1.LTS C2000WARE=/opt/ti/C2000Ware_5_02_00_00
#
# writes DIR/amb_fw.out (to flash with UniFlash) and DIR/amb_fw.hex (Intel hex of the flash
# image, for a production programmer), and the link map DIR/amb_fw.map.

CG_TOOL_ROOT ?=
C2000WARE    ?=

CL2000  = $(CG_TOOL_ROOT)/bin/cl2000
HEX2000 = $(CG_TOOL_ROOT)/bin/hex2000
HEADERS = $(C2000WARE)/device_support/f2833x/headers

# C28x with FPU32, large memory model, COFF ABI (F28335_amb.cmd and the header files' .cmd
# are written for it), C99, optimised; every warning shown with its number.
CFLAGS  = -v28 -ml -mt --float_support=fpu32 --abi=coffabi -O2 --c99 \
          --diag_warning=225 --display_error_number --emit_warnings_as_errors \
          --include_path=. --include_path=$(HEADERS)/include --include_path=$(CG_TOOL_ROOT)/include
LDFLAGS = -z -m amb_fw.map --stack_size=0x380 --heap_size=0 --rom_model --warn_sections \
          --reread_libs -i$(CG_TOOL_ROOT)/lib -i$(HEADERS)/cmd

# every C file of the folder (generated controller and shell) and TI's register definitions
SOURCES = $(sort $(wildcard *.c))
OBJECTS = $(SOURCES:.c=.obj) DSP2833x_GlobalVariableDefs.obj amb_codestart.obj

.PHONY: all clean check-tools

all: amb_fw.out amb_fw.hex

check-tools:
	@test -x "$(CL2000)" || { echo "error: set CG_TOOL_ROOT to TI's C2000 code generation tools (bin/cl2000)"; exit 2; }
	@test -f "$(HEADERS)/include/DSP2833x_Device.h" || { echo "error: set C2000WARE to a C2000Ware installation (device_support/f2833x)"; exit 2; }

%.obj: %.c | check-tools
	$(CL2000) $(CFLAGS) --output_file=$@ -c $<

DSP2833x_GlobalVariableDefs.obj: $(HEADERS)/source/DSP2833x_GlobalVariableDefs.c | check-tools
	$(CL2000) $(CFLAGS) --output_file=$@ -c $<

amb_codestart.obj: amb_codestart.asm | check-tools
	$(CL2000) $(CFLAGS) --output_file=$@ -c $<

amb_fw.out: $(OBJECTS) F28335_amb.cmd
	$(CL2000) $(CFLAGS) $(LDFLAGS) -o $@ $(OBJECTS) F28335_amb.cmd DSP2833x_Headers_nonBIOS.cmd -l rts2800_fpu32.lib

amb_fw.hex: amb_fw.out
	$(HEX2000) --intel --romwidth=16 --memwidth=16 --outfile=$@ $<

clean:
	rm -f *.obj amb_fw.out amb_fw.hex amb_fw.map
