# hil_plant: the fixed-step C model of the rig (library), its offline runner and tools.
#
#   $(B)/libhil_plant.a          the plant library: #include "hil_plant/plant.h" with
#                                INCLUDES += $(HIL_PLANT_INCLUDES); link it and -lm
#   $(B)/hil_plant_sim           offline open-loop runner (prescribed speed / air), CSV out
#   $(B)/hil_plant_sma_modulus   complex modulus of the SMA law on a (T, A, f) grid
#   make bench-plant             speed benchmark (steps/s, real-time factor, RSS, vs NumPy)
#   $(B)/hil_plant               the HIL plant node on SocketCAN (hil_plant/node/module.mk)
#
# Every object of hil_plant/ compiles into $(B)/obj/hil_plant/ (hil_plant/src/x.c ->
# $(B)/obj/hil_plant/src/x.o), so that $(B)/hil_plant is the node program.

HIL_PLANT_INCLUDES := -Ihil_plant/include
HIL_PLANT_SRC := $(wildcard hil_plant/src/*.c)
HIL_PLANT_OBJ_DIR := $(B)/obj/hil_plant
HIL_PLANT_OBJ := $(HIL_PLANT_SRC:hil_plant/%.c=$(HIL_PLANT_OBJ_DIR)/%.o)
HIL_PLANT_MODEL_OBJS := $(foreach d,src tools bench,$(HIL_PLANT_OBJ_DIR)/$(d)/%.o)

$(HIL_PLANT_OBJ_DIR)/%.o: INCLUDES += $(HIL_PLANT_INCLUDES)
$(HIL_PLANT_MODEL_OBJS): EXTRA_CFLAGS += -Wshadow
# Speed (make bench-plant), results unchanged: -O3 only adds vectorisation and unrolling (no
# reassociation), -fno-math-errno lets sqrt be one instruction (errno is never read here).
# Not for the sanitizer build, which keeps its -O1.
ifneq ($(SAN),1)
$(HIL_PLANT_MODEL_OBJS): EXTRA_CFLAGS += -O3 -fno-math-errno
endif

$(B)/libhil_plant.a: $(HIL_PLANT_OBJ)
	$(archive)

# the tools parse their arguments with cli/ (checked numbers, outputs, exit codes)
$(HIL_PLANT_OBJ_DIR)/tools/%.o: INCLUDES += $(CLI_ARGS_INCLUDES)

$(B)/hil_plant_sim: $(HIL_PLANT_OBJ_DIR)/tools/hil_plant_sim.o $(B)/libhil_plant.a $(CLI_ARGS_LIB)
	$(link_c)

$(B)/hil_plant_sma_modulus: $(HIL_PLANT_OBJ_DIR)/tools/hil_plant_sma_modulus.o $(B)/libhil_plant.a \
    $(CLI_ARGS_LIB)
	$(link_c)

LIBS += $(B)/libhil_plant.a
BINS += $(B)/hil_plant_sim $(B)/hil_plant_sma_modulus

# ---- unit tests (Unity): tests/c/plant/test_plant_<module>.c -> $(B)/tests/plant/... ----
HIL_PLANT_TEST_SRC := $(wildcard tests/c/plant/test_plant_*.c)
HIL_PLANT_TESTS    := $(patsubst tests/c/plant/%.c,$(B)/tests/plant/%,$(HIL_PLANT_TEST_SRC))
$(B)/tests/c/plant/%.o: INCLUDES += $(HIL_PLANT_INCLUDES) $(UNITY_INCLUDES)
$(HIL_PLANT_TEST_SRC:%.c=$(B)/%.o): | $(UNITY_SRC)

$(B)/tests/plant/%: $(B)/tests/c/plant/%.o $(B)/libhil_plant.a $(UNITY_OBJ)
	@mkdir -p $(@D)
	$(CC) $(BASE_LDFLAGS) $(EXTRA_LDFLAGS) -o $@ $(filter %.o %.a,$^) $(LDLIBS)

C_TESTS += $(HIL_PLANT_TESTS)
# tests/python/plant drives build/hil_plant_sim and build/hil_plant_sma_modulus (in BINS, so
# `make all`, which `make test` runs first, builds them)

.PHONY: hil_plant bench-plant
## hil_plant: every hil_plant target of this build
hil_plant: $(B)/libhil_plant.a $(B)/hil_plant_sim $(B)/hil_plant_sma_modulus $(HIL_PLANT_TESTS)

## bench-plant: speed of the plant (C vs NumPy), not a test
bench-plant: $(B)/hil_plant_sim $(B)/hil_plant_bench | $(BOOTSTRAP_STAMP)
	@$(PYTHON) hil_plant/bench/bench_plant.py --build $(B)

$(B)/hil_plant_bench: $(HIL_PLANT_OBJ_DIR)/bench/bench_plant.o $(B)/libhil_plant.a
	$(link_c)

include hil_plant/node/module.mk

# sources for the format and lint checks
C_SOURCE_DIRS += hil_plant
PY_SOURCE_DIRS += hil_plant
