# firmware/firmware.mk - the Cortex-M4F replay image (included by the top Makefile).
#
#   make firmware         toolchain (tools/ensure-toolchain.sh), replay data, and the
#                         float image build/firmware/tiltmrac_fw.elf (+ .map, .su, .ci; with LTO the
#                         ltrans stage's tiltmrac_fw.ltrans0.ltrans.su, .ci)
#   make firmware-host    the double-precision host reference build/firmware/replay_host
#   make firmware-run     run the image under QEMU (mps2-an386, semihosting)
#   make firmware-base    the same image of the sources at FW_BASE_REV (cpp/, generated/),
#                         with this harness: the "before" of the report's figures
#   make firmware-report  flash / RAM / stack / instructions of a step into BENCHMARKS.md
#
# Paths are relative to the repository root. The outer targets only call a
# sub-make with FW_INNER=1, so including this file costs nothing for the other
# targets of the top Makefile (the source scan below runs only inside).
PY ?= .venv/bin/python

FW_DIR := build/firmware
FW_ELF := $(FW_DIR)/tiltmrac_fw.elf
FW_MAP := $(FW_DIR)/tiltmrac_fw.map
FW_HOST := $(FW_DIR)/replay_host
FW_TIMEOUT ?= 120
# semihosting console on QEMU's stdout (without a chardev QEMU 7.2 writes it to stderr);
# the image's exit status is QEMU's (SYS_EXIT_EXTENDED)
FW_QEMU := qemu-system-arm -M mps2-an386 -cpu cortex-m4 -display none -monitor none -serial none \
  -chardev stdio,id=semihost -semihosting-config enable=on,target=native,chardev=semihost
# FW_PACKAGE: the installed package's stamp, when the top Makefile includes this file; the
# replay data is computed with it (tiltmrac.kernels.theta), so a rebuilt package remakes it
FW_SUBMAKE = $(MAKE) --no-print-directory -f firmware/firmware.mk FW_INNER=1 PY=$(PY) \
  $(if $(STAMPS),FW_PACKAGE=$(STAMPS)/build)

.PHONY: firmware firmware-host firmware-run firmware-report firmware-base

# the revision the report's "before" column is built from (benchmarks/firmware_report.py: BASE_REV),
# with the 16 KB stack reservation and the -O2 its firmware.mk had, without LTO (as then)
FW_BASE_REV ?= 98732fe
FW_BASE_SRC := build/firmware-base/src

# make_replay.py needs the installed package (tiltmrac.kernels: Theta, P of (40)): when this
# file is included by the top Makefile after STAMPS is set, build it first
firmware firmware-host: $(if $(STAMPS),| $(STAMPS)/build)

firmware:
	bash tools/ensure-toolchain.sh
	+$(FW_SUBMAKE) fw-image

firmware-host:
	+$(FW_SUBMAKE) fw-host

firmware-run: firmware
	timeout $(FW_TIMEOUT) $(FW_QEMU) -kernel $(FW_ELF)

firmware-report: firmware firmware-host firmware-base
	$(PY) benchmarks/firmware_report.py

# FW_BASE_REV's controller sources, extracted once (a stamp per revision), this firmware/
# copied over on every run, the same recorded flight: make builds only what changed
firmware-base: firmware
	@mkdir -p $(FW_BASE_SRC)/build/firmware
	@if [ ! -f $(FW_BASE_SRC)/.rev-$(FW_BASE_REV) ]; then \
	  git archive $(FW_BASE_REV) cpp generated | tar -x -C $(FW_BASE_SRC) && touch $(FW_BASE_SRC)/.rev-$(FW_BASE_REV); fi
	@cp -pr firmware $(FW_BASE_SRC)/
	@cp -p $(FW_DIR)/replay_data.h $(FW_BASE_SRC)/$(FW_DIR)/replay_data.h
	+$(MAKE) --no-print-directory -C $(FW_BASE_SRC) -f firmware/firmware.mk FW_INNER=1 PY=$(abspath $(PY)) FW_STACK=16384 FW_OPT=-O2 FW_LTO= fw-image

ifdef FW_INNER
# ---------------------------------------------------------------------------
# the real rules (sub-make)

# The replay's main; its closure of tr_* calls (firmware/sources.py: each
# called tr_<name> mapped to the generated/ or cpp/ file that defines it,
# transitively) is what gets compiled: only the kernels the controller calls.
FW_MAIN ?= firmware/replay.c
FW_CLOSURE := $(shell $(PY) firmware/sources.py $(FW_MAIN))
ifeq ($(strip $(FW_CLOSURE)),)
$(error firmware/sources.py found nothing for $(FW_MAIN))
endif
FW_LIB_SRCS := $(filter generated/% cpp/%,$(FW_CLOSURE))
FW_APP_SRCS := $(FW_MAIN)

FW_CC := arm-none-eabi-gcc
FW_ARCH := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
# -Os: the generated kernels are long straight-line code, and flash is the scarce resource
# (BENCHMARKS.md's firmware section gives flash and instructions of a step against -O2's)
FW_OPT ?= -Os
FW_CFLAGS_UNIT := $(FW_ARCH) -DTR_REAL_FLOAT $(FW_OPT) -ffunction-sections -fdata-sections -fstack-usage \
  -fcallgraph-info=su -Wall -Wextra -Werror -Wdouble-promotion
# link-time optimization of the controller: its objects (generated/, cpp/) are compiled to GIMPLE
# and the link optimizes them as one unit: inlining and dead-code removal across the kernels. One
# partition, so that one ltrans object holds all of the controller's code and its -fstack-usage /
# -fcallgraph-info files, written next to the ELF (-dumpdir: tiltmrac_fw.ltrans0.ltrans.su, .ci),
# give the static stack bound whole. The harness (replay.c, semihost.c) stays out of it, compiled
# alone: nothing of the controller is inlined into main, so the link map tells the two apart.
# large-stack-frame-growth=0: no inlining may grow a frame already over 256 B (gcc's large-stack-
# frame), so the bound stays within the 3 KiB reservation (unlimited, tr_bvls inlined into
# tr_allocate and the step's callees into it raise it from 2,464 to 3,248 B for 320 B less code).
# Empty (FW_LTO=) compiles and links the controller's objects as separate units, as make
# firmware-base does.
FW_LTO ?= -flto -flto-partition=one --param=large-stack-frame-growth=0
FW_CFLAGS := $(FW_CFLAGS_UNIT) $(FW_LTO)
FW_CPPFLAGS := -Igenerated -Icpp -Ifirmware -I$(FW_DIR) -MMD -MP
# newlib-nano (smaller reent struct); no crt0 (startup.S is the entry); no libnosys,
# no `end` symbol: anything that needs _sbrk (malloc, printf) fails to link
# the main stack the linker reserves (bytes): 3 KiB. The report's static bound, the deepest call
# chain from main through the .su/.ci files (every call direct: the bound is complete), is 2,464 B
# with LTO (main 616 -> tr_controller_step 856 -> tr_allocate 248 -> tr_bvls 688 -> tr_bvls_solve
# 56; 2,360 B without); the high-water mark painted and measured under QEMU 1,752 B (1,776 B
# without). tests/test_firmware.py keeps 512 B above the static bound and 1 KiB above the mark.
FW_STACK ?= 3072
# with LTO the link runs the compiler (and writes the .su/.ci of its ltrans stage: the objects
# compiled to GIMPLE have none; the rules below remove stale ones): it gets the objects' flags
FW_LDFLAGS := $(if $(FW_LTO),$(FW_CFLAGS) -dumpdir $(FW_ELF:.elf=.),$(FW_ARCH)) -nostartfiles --specs=nano.specs -T firmware/mps2_an386.ld \
  -Wl,--defsym=STACK_SIZE=$(FW_STACK) -Wl,--gc-sections -Wl,-Map=$(FW_MAP) -Wl,--cref -Wl,--no-warn-rwx-segments
FW_LIBS := -lm -lc -lgcc

FW_OBJ := $(FW_DIR)/obj
# the flags the objects and the image were built with: rewritten when they differ (FW_OPT=-O2,
# FW_LTO=, FW_STACK=... on the command line, or an edit here), so that everything then rebuilds
FW_FLAGS := $(FW_OBJ)/flags
$(shell mkdir -p $(FW_OBJ) && { echo '$(FW_CFLAGS) | $(FW_LDFLAGS)' | cmp -s - $(FW_FLAGS) || \
  echo '$(FW_CFLAGS) | $(FW_LDFLAGS)' > $(FW_FLAGS); })
FW_LIB_OBJS := $(addprefix $(FW_OBJ)/,$(notdir $(FW_LIB_SRCS:.c=.o)))
FW_APP_OBJS := $(addprefix $(FW_OBJ)/,$(notdir $(FW_APP_SRCS:.c=.o))) $(FW_OBJ)/semihost.o $(FW_OBJ)/startup.o

HOST_CC ?= gcc
HOST_CFLAGS := -O2 -Wall -Wextra -Werror
HOST_OBJ := $(FW_DIR)/host
HOST_OBJS := $(addprefix $(HOST_OBJ)/,$(notdir $(FW_LIB_SRCS:.c=.o) $(FW_APP_SRCS:.c=.o))) $(HOST_OBJ)/host_io.o

.PHONY: fw-image fw-host
fw-image: $(FW_ELF)
	@arm-none-eabi-size -A $(FW_ELF) | awk '$$1 ~ /^\.(isr_vector|text|rodata|replay|data|bss|stack)$$/'
	@echo "firmware: $(FW_ELF) ($(words $(FW_LIB_SRCS)) controller sources: $(notdir $(FW_LIB_SRCS)))"
fw-host: $(FW_HOST)

$(FW_DIR)/replay_data.h: firmware/make_replay.py $(FW_PACKAGE)
	@mkdir -p $(@D)
	$(PY) firmware/make_replay.py --out $@

$(FW_OBJ)/%.o: generated/%.c firmware/firmware.mk $(FW_FLAGS)
	@mkdir -p $(@D)
	@rm -f $(@:.o=.su) $(@:.o=.ci)
	$(FW_CC) $(FW_CFLAGS) $(FW_CPPFLAGS) -c $< -o $@
$(FW_OBJ)/%.o: cpp/%.c firmware/firmware.mk $(FW_FLAGS)
	@mkdir -p $(@D)
	@rm -f $(@:.o=.su) $(@:.o=.ci)
	$(FW_CC) $(FW_CFLAGS) $(FW_CPPFLAGS) -c $< -o $@
$(FW_OBJ)/%.o: firmware/%.c $(FW_DIR)/replay_data.h firmware/firmware.mk $(FW_FLAGS)
	@mkdir -p $(@D)
	$(FW_CC) $(FW_CFLAGS_UNIT) $(FW_CPPFLAGS) -c $< -o $@
$(FW_OBJ)/startup.o: firmware/startup.S firmware/firmware.mk $(FW_FLAGS)
	@mkdir -p $(@D)
	$(FW_CC) $(FW_ARCH) -x assembler-with-cpp -c $< -o $@

$(FW_ELF): $(FW_LIB_OBJS) $(FW_APP_OBJS) firmware/mps2_an386.ld firmware/firmware.mk $(FW_FLAGS)
	$(FW_CC) $(FW_LDFLAGS) -o $@ $(FW_APP_OBJS) $(FW_LIB_OBJS) $(FW_LIBS)

$(HOST_OBJ)/%.o: generated/%.c
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $(FW_CPPFLAGS) -c $< -o $@
$(HOST_OBJ)/%.o: cpp/%.c
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $(FW_CPPFLAGS) -c $< -o $@
$(HOST_OBJ)/%.o: firmware/%.c $(FW_DIR)/replay_data.h
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) $(FW_CPPFLAGS) -c $< -o $@

$(FW_HOST): $(HOST_OBJS)
	$(HOST_CC) -o $@ $(HOST_OBJS) -lm

-include $(wildcard $(FW_OBJ)/*.d $(HOST_OBJ)/*.d)
endif
