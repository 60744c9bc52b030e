# firmware: the rig controller. Portable core + protocol (no OS header, no malloc), the CAN
# codec generated from firmware/rig.dbc at build time, boards, SIL runner, cross builds.
#
#   $(B)/gen/firmware/rigcan.{c,h}   cantools generate_c_source output (never committed)
#   $(B)/gen/firmware/rig_enums.h    the DBC's value tables as C enums and fault-bit masks
#   $(B)/gen/firmware/rig_bounds.h   every signal's [min, max] (+ resolution, clamp, decode)
#   $(B)/gen/python/rig_dbc_enums.py the same as Python enums (rig_host.dbc_enums loads it);
#                                    both by rig_host.dbcgen, which also fails the build when
#                                    a signal's value names or an LCM constant disagree with
#                                    the value tables
#   $(B)/libfirmware_protocol.a      codec + E2E (CRC-8, alive counter, rx validation)
#                                    -- the HIL plant node links this too
#   $(B)/libfirmware_core.a          controller core (needs libfirmware_protocol.a)
#
# For other components: INCLUDES += $(FW_PROTOCOL_INCLUDES) and make objects that include
# rigcan.h depend (order-only) on $(B)/gen/firmware/rigcan.h. The Linux board links the
# POSIX real-time kit (posix_rt/: SocketCAN adapter, stop signal, histogram, SCHED_FIFO).

FW_DBC      := firmware/rig.dbc
FW_GEN      := $(B)/gen/firmware
FW_GEN_C    := $(FW_GEN)/rigcan.c
FW_GEN_H    := $(FW_GEN)/rigcan.h
FW_GEN_ENUMS := $(FW_GEN)/rig_enums.h
FW_GEN_BOUNDS := $(FW_GEN)/rig_bounds.h
FW_GEN_PY   := $(B)/gen/python/rig_dbc_enums.py
FW_DBCGEN   := host_tools/src/rig_host/dbcgen.py
FW_WARN     := -Wconversion -Wdouble-promotion -Wshadow -Wpedantic
FW_PROTOCOL_INCLUDES = -Ifirmware/protocol -I$(B)/gen/firmware
FW_INCLUDES = -Ifirmware/core -Ifirmware/node -Ifirmware/flat $(FW_PROTOCOL_INCLUDES)
CANTOOLS    := .venv/bin/cantools
FW_CANTOOLS_ARGS := generate_c_source --database-name rigcan --use-float --use-round

# One cantools run writes the codec, one dbcgen run the enumerations (grouped target, so
# whatever waits for rigcan.h also finds rig_enums.h); float_only.py then makes the codec's
# encode helper float -> uint32 (no software double or 64-bit conversion on the targets).
$(FW_GEN_C) $(FW_GEN_H) $(FW_GEN_ENUMS) $(FW_GEN_BOUNDS) $(FW_GEN_PY) &: $(FW_DBC) $(FW_DBCGEN) \
    firmware/codegen/float_only.py $(wildcard lcm_types/*.lcm) | $(BOOTSTRAP_STAMP)
	@mkdir -p $(FW_GEN)
	$(CANTOOLS) $(FW_CANTOOLS_ARGS) -o $(FW_GEN) $(FW_DBC) >/dev/null
	$(PYTHON) firmware/codegen/float_only.py $(FW_GEN_C)
	.venv/bin/python -m rig_host.dbcgen $(FW_DBC) --c $(FW_GEN_ENUMS) \
	    --bounds-c $(FW_GEN_BOUNDS) --py $(FW_GEN_PY) --lcm $(wildcard lcm_types/*.lcm)

$(B)/firmware/%.o: EXTRA_CFLAGS += $(FW_WARN)
$(B)/firmware/%.o: INCLUDES += $(FW_INCLUDES)
$(B)/gen/firmware/%.o: EXTRA_CFLAGS += $(FW_WARN)
$(B)/gen/firmware/%.o: INCLUDES += -I$(B)/gen/firmware

FW_PROTOCOL_SRC := $(wildcard firmware/protocol/*.c)
FW_PROTOCOL_OBJ := $(FW_PROTOCOL_SRC:%.c=$(B)/%.o) $(FW_GEN)/rigcan.o
$(FW_PROTOCOL_SRC:%.c=$(B)/%.o): | $(FW_GEN_H)

$(B)/libfirmware_protocol.a: $(FW_PROTOCOL_OBJ)
	$(archive)

LIBS += $(B)/libfirmware_protocol.a

FW_CORE_SRC := $(wildcard firmware/core/*.c) $(wildcard firmware/node/*.c) \
    $(wildcard firmware/flat/*.c)
FW_CORE_OBJ := $(FW_CORE_SRC:%.c=$(B)/%.o)
$(FW_CORE_OBJ): | $(FW_GEN_H)
$(B)/firmware/node/%.o: INCLUDES += -Ifirmware/node

$(B)/libfirmware_core.a: $(FW_CORE_OBJ)
	$(archive)

LIBS += $(B)/libfirmware_core.a

# ---- unit tests (Unity): tests/c/firmware/test_fw_<module>.c -> $(B)/tests/firmware/... ----
# The same sources run on every target: here (x86-64, also with ASan/UBSan), PowerPC 750
# and Cortex-M4F (cross builds below).
FW_TEST_SRC  := $(wildcard tests/c/firmware/test_fw_*.c)
FW_TESTS     := $(patsubst tests/c/firmware/%.c,$(B)/tests/firmware/%,$(FW_TEST_SRC))
$(B)/tests/c/firmware/%.o: EXTRA_CFLAGS += -Wconversion -Wdouble-promotion
$(B)/tests/c/firmware/%.o: INCLUDES += $(FW_INCLUDES) $(UNITY_INCLUDES)
$(FW_TEST_SRC:%.c=$(B)/%.o): | $(FW_GEN_H) $(UNITY_SRC)

$(B)/tests/firmware/%: $(B)/tests/c/firmware/%.o $(B)/libfirmware_core.a \
    $(B)/libfirmware_protocol.a $(UNITY_OBJ)
	@mkdir -p $(@D)
	$(CC) $(BASE_LDFLAGS) -o $@ $(filter %.o,$^) $(filter %.a,$^) $(LDLIBS)

C_TESTS += $(FW_TESTS)

# The E2E test vectors (firmware/e2e_vectors.csv) as a C array for test_fw_e2e_vectors.c.
FW_E2E_VECTORS_H := $(FW_GEN)/e2e_vectors.h
$(FW_E2E_VECTORS_H): firmware/e2e_vectors.csv firmware/codegen/e2e_vectors_h.py | $(BOOTSTRAP_STAMP)
	@mkdir -p $(@D)
	$(PYTHON) firmware/codegen/e2e_vectors_h.py $< $@
$(B)/tests/c/firmware/test_fw_e2e_vectors.o: $(FW_E2E_VECTORS_H)

# The DS1103-like board's glue (boards/ds1103_like) is tested on every target against the
# simulated HAL of its test (interrupts driven by the test).
FW_DS_DIR      := firmware/boards/ds1103_like
FW_DS_INCLUDES := -I$(FW_DS_DIR)
FW_DS_SRC      := $(FW_DS_DIR)/ds_board.c
$(B)/$(FW_DS_DIR)/%.o: INCLUDES += $(FW_DS_INCLUDES)
$(B)/tests/c/firmware/test_fw_ds1103.o: INCLUDES += $(FW_DS_INCLUDES)
$(FW_DS_SRC:%.c=$(B)/%.o): | $(FW_GEN_H)
$(B)/tests/firmware/test_fw_ds1103: $(FW_DS_SRC:%.c=$(B)/%.o)

.PHONY: firmware
## firmware: every firmware target of the host build
firmware: $(B)/libfirmware_protocol.a $(B)/libfirmware_core.a $(FW_TESTS)

# ---- rig_sil: controller node + plant library in one process (needs hil_plant) ----
# sched_csv.c: the schedule-table reader (also a fuzz target, tests/fuzz/)
$(B)/firmware/sil/%.o: INCLUDES += -Ihil_plant/include $(CLI_ARGS_INCLUDES)
$(B)/firmware/sil/rig_sil.o $(B)/firmware/sil/sched_csv.o: | $(FW_GEN_H)
$(B)/rig_sil: $(B)/firmware/sil/rig_sil.o $(B)/firmware/sil/sched_csv.o $(B)/libfirmware_core.a \
    $(B)/libfirmware_protocol.a $(B)/libhil_plant.a $(CLI_ARGS_LIB)
	$(link_c)
BINS += $(B)/rig_sil

# ---- rig_ctrl: the Linux/SocketCAN board ----
$(B)/firmware/boards/linux/%.o: INCLUDES += $(POSIX_RT_INCLUDES) $(CLI_ARGS_INCLUDES)
$(B)/firmware/boards/linux/rig_ctrl.o: | $(FW_GEN_H)
$(B)/rig_ctrl: $(B)/firmware/boards/linux/rig_ctrl.o $(B)/libfirmware_core.a \
    $(B)/libfirmware_protocol.a $(B)/libposix_rt.a $(CLI_ARGS_LIB)
	$(link_c)
BINS += $(B)/rig_ctrl
firmware: $(B)/rig_ctrl $(B)/rig_sil

# ---- cross builds ------------------------------------------------------------------------
# The same portable sources (core, node, protocol, generated codec) for other targets.
FW_PORTABLE_SRC := $(FW_CORE_SRC) $(FW_PROTOCOL_SRC)
FW_CROSS_CFLAGS := -std=c11 -Wall -Wextra -Werror $(FW_WARN) -Ifirmware/core -Ifirmware/node \
    -Ifirmware/flat -Ifirmware/protocol -I$(FW_GEN) -MMD -MP

# PowerPC 750 (32-bit big-endian, the DS1103's processor family): the firmware unit tests,
# static, run by `make test` under `qemu-ppc -cpu 750gx`.
PPC_CC    := powerpc-linux-gnu-gcc
PPC_DIR   := $(B)/ppc
PPC_ARCH  := -mcpu=750
PPC_CFLAGS := $(FW_CROSS_CFLAGS) $(PPC_ARCH) -O2 -g $(UNITY_INCLUDES)
PPC_FW_OBJ := $(FW_PORTABLE_SRC:%.c=$(PPC_DIR)/%.o) $(PPC_DIR)/gen/firmware/rigcan.o
PPC_UNITY_OBJ := $(PPC_DIR)/third_party/unity/unity.o
FW_PPC_TESTS := $(patsubst tests/c/firmware/%.c,$(PPC_DIR)/tests/firmware/%,$(FW_TEST_SRC))

$(PPC_UNITY_OBJ): $(UNITY_SRC)
	@mkdir -p $(@D)
	$(PPC_CC) $(PPC_ARCH) $(CSTD) -O2 -g $(UNITY_DEFINES) -w -c $< -o $@
$(PPC_DIR)/%.o: %.c | $(FW_GEN_H)
	@mkdir -p $(@D)
	$(PPC_CC) $(PPC_CFLAGS) -c $< -o $@
$(PPC_DIR)/gen/firmware/rigcan.o: $(FW_GEN_C)
	@mkdir -p $(@D)
	$(PPC_CC) $(PPC_CFLAGS) -c $< -o $@
$(PPC_DIR)/tests/c/firmware/%.o: tests/c/firmware/%.c | $(FW_GEN_H) $(UNITY_SRC)
	@mkdir -p $(@D)
	$(PPC_CC) $(PPC_CFLAGS) $(FW_DS_INCLUDES) -c $< -o $@
$(PPC_DIR)/tests/firmware/test_fw_ds1103: $(FW_DS_SRC:%.c=$(PPC_DIR)/%.o)
$(PPC_DIR)/tests/c/firmware/test_fw_e2e_vectors.o: $(FW_E2E_VECTORS_H)
$(FW_DS_SRC:%.c=$(PPC_DIR)/%.o): PPC_CFLAGS += $(FW_DS_INCLUDES)
$(PPC_DIR)/tests/firmware/%: $(PPC_DIR)/tests/c/firmware/%.o $(PPC_FW_OBJ) $(PPC_UNITY_OBJ)
	@mkdir -p $(@D)
	$(PPC_CC) $(PPC_ARCH) -static -o $@ $(filter %.o,$^) -lm

.PHONY: cross cross-ppc cross-m4f
## cross-ppc: the firmware unit tests for PowerPC 750 (run: qemu-ppc -cpu 750gx FILE)
cross-ppc: $(FW_PPC_TESTS)
TEST_EXTRA_TARGETS += $(FW_PPC_TESTS)
TEST_RUNNER_ARGS += --ppc-tests "$(FW_PPC_TESTS)"

# Cortex-M4F (hard float, newlib-nano): core + node + codec + a minimal board, linked into
# an ELF whose flash/RAM use `make cross` prints.
M4_CC     := arm-none-eabi-gcc
M4_SIZE   := arm-none-eabi-size
M4_DIR    := $(B)/cortex-m4f
M4_ARCH   := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
# -fstack-usage / -fcallgraph-info: per-function stack and call edges (.su, .ci next to each
# object) for the deepest-chain figure of make bench-firmware.
M4_CFLAGS := $(FW_CROSS_CFLAGS) $(M4_ARCH) -Os -g -ffunction-sections -fdata-sections \
    -fstack-usage -fcallgraph-info=su
M4_LD     := firmware/boards/cortex_m4f/rig_m4f.ld
M4_FW_OBJ := $(FW_PORTABLE_SRC:%.c=$(M4_DIR)/%.o) $(M4_DIR)/gen/firmware/rigcan.o
M4_OBJ    := $(FW_PORTABLE_SRC:%.c=$(M4_DIR)/%.o) $(M4_DIR)/gen/firmware/rigcan.o \
    $(patsubst %.c,$(M4_DIR)/%.o,$(wildcard firmware/boards/cortex_m4f/*.c))

$(M4_DIR)/%.o: %.c | $(FW_GEN_H)
	@mkdir -p $(@D)
	$(M4_CC) $(M4_CFLAGS) -c $< -o $@
$(M4_DIR)/gen/firmware/rigcan.o: $(FW_GEN_C)
	@mkdir -p $(@D)
	$(M4_CC) $(M4_CFLAGS) -c $< -o $@
$(M4_DIR)/rig_fw.elf: $(M4_OBJ) $(M4_LD)
	$(M4_CC) $(M4_ARCH) -nostartfiles --specs=nano.specs --specs=nosys.specs -T $(M4_LD) \
	    -Wl,--gc-sections -Wl,-Map=$(M4_DIR)/rig_fw.map -o $@ $(M4_OBJ) -lm

## cross-m4f: the Cortex-M4F firmware image and its size
# No software double, 64-bit division or float->64-bit conversion in the image (the tick
# runs on a single-precision FPU with a 32-bit divider).
M4_NM        := arm-none-eabi-nm
M4_FORBIDDEN := --forbid '__aeabi_d*' --forbid '__aeabi_*ldivmod' --forbid '__aeabi_f2*lz'
# (the image, and every portable object: also those the image does not link, rig_flat)
cross-m4f: $(M4_DIR)/rig_fw.elf $(M4_FW_OBJ)
	@$(M4_SIZE) $<
	@$(PYTHON) scripts/cross/m4f_size.py $< --flash-goal 20480 --ram-goal 4096
	@$(PYTHON) scripts/cross/nm_check.py --nm $(M4_NM) $(M4_FORBIDDEN) --what cortex-m4f \
	    $< $(M4_FW_OBJ)

# The firmware unit tests on an emulated Cortex-M4F with hard float: QEMU's mps2-an386 board
# (boards/mps2_an386: start-up with FPU enable, linker script), newlib-nano with semihosting
# (rdimon), the same objects as the image. `make test` runs them under
# qemu-system-arm -M mps2-an386 -semihosting; main's return value is qemu's exit status.
M4T_BOARD := firmware/boards/mps2_an386
M4T_LD    := $(M4T_BOARD)/mps2_an386.ld
M4T_OBJ   := $(M4_DIR)/$(M4T_BOARD)/startup.o $(M4_DIR)/third_party/unity/unity.o
M4T_LDFLAGS := $(M4_ARCH) -nostartfiles --specs=nano.specs --specs=rdimon.specs -T $(M4T_LD) \
    -Wl,--gc-sections
FW_M4F_TESTS := $(patsubst tests/c/firmware/%.c,$(M4_DIR)/tests/firmware/%.elf,$(FW_TEST_SRC))

$(M4_DIR)/third_party/unity/unity.o: $(UNITY_SRC)
	@mkdir -p $(@D)
	$(M4_CC) $(M4_ARCH) $(CSTD) -Os -g $(UNITY_DEFINES) -w -c $< -o $@
$(M4_DIR)/tests/c/firmware/%.o: tests/c/firmware/%.c | $(FW_GEN_H) $(UNITY_SRC)
	@mkdir -p $(@D)
	$(M4_CC) $(M4_CFLAGS) $(UNITY_INCLUDES) $(FW_DS_INCLUDES) -c $< -o $@
$(M4_DIR)/tests/firmware/test_fw_ds1103.elf: $(FW_DS_SRC:%.c=$(M4_DIR)/%.o)
$(M4_DIR)/tests/c/firmware/test_fw_e2e_vectors.o: $(FW_E2E_VECTORS_H)
$(FW_DS_SRC:%.c=$(M4_DIR)/%.o): M4_CFLAGS += $(FW_DS_INCLUDES)
$(M4_DIR)/tests/firmware/%.elf: $(M4_DIR)/tests/c/firmware/%.o $(M4_FW_OBJ) $(M4T_OBJ) $(M4T_LD)
	@mkdir -p $(@D)
	$(M4_CC) $(M4T_LDFLAGS) -o $@ $(filter %.o,$^) -lm

.PHONY: cross-m4f-tests
## cross-m4f-tests: the firmware unit tests for the emulated Cortex-M4F (run: see tests/run_tests.py)
cross-m4f-tests: $(FW_M4F_TESTS)
TEST_EXTRA_TARGETS += $(FW_M4F_TESTS)
TEST_RUNNER_ARGS += --m4f-tests "$(FW_M4F_TESTS)"

# The DS1103-like board for its processor: PowerPC 750, freestanding (no hosted libc), the
# portable sources + codec + the board glue partially linked into one object; nm checks that
# it needs nothing outside the board's HAL (ds_hal_*) and this list of libc functions.
DS_PPC_DIR    := $(B)/ds1103-ppc750
DS_PPC_CFLAGS := $(FW_CROSS_CFLAGS) $(FW_DS_INCLUDES) -mcpu=750 -ffreestanding -O2 -g
DS_PPC_OBJ    := $(patsubst %.c,$(DS_PPC_DIR)/%.o,$(FW_PORTABLE_SRC) $(FW_DS_SRC)) \
    $(DS_PPC_DIR)/gen/firmware/rigcan.o
DS_PPC_LIBC   := memcpy,memset,memmove,memcmp,floorf,roundf
$(DS_PPC_DIR)/%.o: %.c | $(FW_GEN_H)
	@mkdir -p $(@D)
	$(PPC_CC) $(DS_PPC_CFLAGS) -c $< -o $@
$(DS_PPC_DIR)/gen/firmware/rigcan.o: $(FW_GEN_C)
	@mkdir -p $(@D)
	$(PPC_CC) $(DS_PPC_CFLAGS) -c $< -o $@
$(DS_PPC_DIR)/ds1103_fw.o: $(DS_PPC_OBJ)
	powerpc-linux-gnu-ld -r -o $@ $^

.PHONY: cross-ds1103
## cross-ds1103: the DS1103-like board for PowerPC 750 (freestanding) + its externals check
cross-ds1103: $(DS_PPC_DIR)/ds1103_fw.o
	@powerpc-linux-gnu-size $<
	@$(PYTHON) scripts/cross/nm_check.py --nm powerpc-linux-gnu-nm --what ds1103-ppc750 \
	    --allow '$(DS_PPC_LIBC)' --allow 'ds_hal_*' $<

# make test also runs the two symbol checks (no soft double on the M4F, the board's externals)
TEST_EXTRA_TARGETS += cross-m4f cross-ds1103

## cross: the cross builds (Cortex-M4F image and tests, PowerPC 750 tests, DS1103-like board)
cross: cross-m4f cross-m4f-tests cross-ppc cross-ds1103

# ---- benchmark: instructions per 1 kHz tick, stack, flash/RAM (prints figures; not a test) --
# x86-64: callgrind counts inside the measured functions of bench_fw.c. Cortex-M4F: the same
# program on the emulated mps2-an386 under qemu -icount shift=0 (1 ns of virtual time per
# instruction), a timer read around the measured calls (boards/mps2_an386/bench_counter.c).
$(B)/firmware/bench/bench_fw.o: | $(FW_GEN_H)
$(B)/firmware/bench/bench_fw: $(B)/firmware/bench/bench_fw.o $(B)/libfirmware_core.a \
    $(B)/libfirmware_protocol.a
	$(link_c)
M4_BENCH_OBJ := $(M4_DIR)/firmware/bench/bench_fw.o $(M4_DIR)/$(M4T_BOARD)/bench_counter.o \
    $(M4_DIR)/$(M4T_BOARD)/startup.o
$(M4_DIR)/bench/bench_fw.elf: $(M4_BENCH_OBJ) $(M4_FW_OBJ) $(M4T_LD)
	@mkdir -p $(@D)
	$(M4_CC) $(M4T_LDFLAGS) -o $@ $(filter %.o,$^) -lm
.PHONY: bench-firmware
## bench-firmware: instructions per controller tick and per ctrl_step on x86-64 (callgrind)
## and on the emulated Cortex-M4F (qemu -icount), stack (deepest chain), flash/RAM
bench-firmware: $(B)/firmware/bench/bench_fw $(M4_DIR)/bench/bench_fw.elf \
    $(M4_DIR)/rig_fw.elf | $(BOOTSTRAP_STAMP)
	@$(PYTHON) firmware/bench/bench_fw.py --build $(B) --doc firmware/README.md

# ---- codec vector tool for tests/python/firmware/test_codec_vectors.py ----
$(B)/tests/c/firmware/fw_vectors.o: | $(FW_GEN_H)
$(B)/tests/firmware/fw_vectors: $(B)/tests/c/firmware/fw_vectors.o $(B)/libfirmware_protocol.a
	$(link_c)
TEST_EXTRA_TARGETS += $(B)/tests/firmware/fw_vectors $(B)/rig_sil $(B)/firmware/bench/bench_fw
firmware: $(B)/tests/firmware/fw_vectors

.PHONY: faults
## faults: the FMEA matrix (firmware/SAFETY.md) in SIL: every plant fault in build/rig_sil and
## 20 normal runs -> out/faults/report.html, out/faults/faults.json, SAFETY.md's measured table
faults: $(B)/rig_sil | $(BOOTSTRAP_STAMP)
	@$(PYTHON) -m rig_host.cli faults --build $(B) --out out/faults --doc firmware/SAFETY.md

# sources for the format and lint checks
C_SOURCE_DIRS += firmware
