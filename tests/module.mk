# tests/fuzz: libFuzzer targets (clang from Debian, with ASan + UBSan) for every decoder and
# parser of the C side (each target's header comment says what it feeds and what it checks):
#
#   fuzz_rig_node      controller node: rig_node_rx + rig_node_step (E2E fixed up on request)
#   fuzz_plant_node    plant node frame handler: hil_node_on_frame + hil_node_end_tick
#   fuzz_plant_config  plant config loader (+ plant_init and steps of what loads)
#   fuzz_tsched        schedule tables: transfer, commit, on/off, look-up
#   fuzz_sched_csv     rig_sil's schedule-table reader
#
#   make fuzz [FUZZ_SECONDS=60] [FUZZ_TARGETS="rig_node ..."]   fuzz each target for that long,
#        starting from its committed corpus tests/fuzz/corpus/<target>/ (new inputs are kept in
#        $(B)/fuzz/corpus/<target>/, crashes in $(B)/fuzz/artifacts/<target>/); prints
#        executions and coverage per target
#   make test          runs every target over its committed corpus plus a short budget
#        (tests/run_tests.py suite "fuzz")
# A crash found by `make fuzz`, once fixed, goes into tests/fuzz/corpus/<target>/ as a file.

FUZZ_CC      := clang-14
FUZZ_DIR     := $(B)/fuzz
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FUZZ_CFLAGS  := $(CSTD) -Wall -Wextra -Werror -O1 -g $(FUZZ_SAN) -fsanitize=fuzzer-no-link \
    -D_POSIX_C_SOURCE=200809L
FUZZ_HIL_NODE_SRC := hil_plant/node/node.c
FUZZ_INCLUDES = -Ifirmware/core -Ifirmware/node -Ifirmware/protocol -Ifirmware/sil \
    -I$(B)/gen/firmware -Ihil_plant/include $(addprefix -I,$(sort $(dir $(FUZZ_HIL_NODE_SRC))))
FUZZ_SECONDS ?= 60
FUZZ_ALL     := rig_node plant_node plant_config tsched sched_csv
FUZZ_TARGETS ?= $(FUZZ_ALL)
FUZZ_BINS    := $(patsubst %,$(FUZZ_DIR)/fuzz_%,$(FUZZ_ALL))

fuzz_obj = $(patsubst %.c,$(FUZZ_DIR)/obj/%.o,$(1))
FUZZ_FW_OBJ    := $(call fuzz_obj,$(FW_CORE_SRC) $(FW_PROTOCOL_SRC) $(FW_GEN_C))
FUZZ_PLANT_OBJ := $(call fuzz_obj,$(HIL_PLANT_SRC))

$(FUZZ_DIR)/obj/%.o: %.c | $(FW_GEN_H)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(FUZZ_INCLUDES) -MMD -MP -c $< -o $@

define fuzz_link
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_SAN) -fsanitize=fuzzer -o $@ $(filter %.o,$^) -lm
endef

$(FUZZ_DIR)/fuzz_rig_node: $(call fuzz_obj,tests/fuzz/fuzz_rig_node.c) $(FUZZ_FW_OBJ)
	$(fuzz_link)
$(FUZZ_DIR)/fuzz_plant_node: $(call fuzz_obj,tests/fuzz/fuzz_plant_node.c $(FUZZ_HIL_NODE_SRC)) \
    $(FUZZ_FW_OBJ) $(FUZZ_PLANT_OBJ)
	$(fuzz_link)
$(FUZZ_DIR)/fuzz_plant_config: $(call fuzz_obj,tests/fuzz/fuzz_plant_config.c) $(FUZZ_PLANT_OBJ)
	$(fuzz_link)
$(FUZZ_DIR)/fuzz_tsched: $(call fuzz_obj,tests/fuzz/fuzz_tsched.c) $(FUZZ_FW_OBJ)
	$(fuzz_link)
$(FUZZ_DIR)/fuzz_sched_csv: $(call fuzz_obj,tests/fuzz/fuzz_sched_csv.c firmware/sil/sched_csv.c)
	$(fuzz_link)

.PHONY: fuzz fuzz-build
## fuzz-build: the libFuzzer targets in build/fuzz/
fuzz-build: $(FUZZ_BINS)

## fuzz: each fuzz target for FUZZ_SECONDS (default 60) from its committed corpus
fuzz: $(FUZZ_BINS) | $(BOOTSTRAP_STAMP)
	@$(PYTHON) tests/fuzz/run_fuzz.py --build $(B) --seconds $(FUZZ_SECONDS) $(FUZZ_TARGETS)

ifeq ($(SAN),0)
TEST_EXTRA_TARGETS += $(FUZZ_BINS)
TEST_RUNNER_ARGS += --fuzz-targets "$(FUZZ_ALL)"
endif
