# hil_plant/node: the HIL plant as a SocketCAN node (build/hil_plant) and the HIL test hooks.
#
#   $(B)/libhil_node.a     node.c: DBC frames <-> plant I/O, tick/lockstep logic (no OS header)
#   $(B)/hil_plant         the node program: plant library + CAN socket + LCM ground truth
#   $(B)/hil_lcm_logger    LCM logger with a deep queue and loss report (lcm-logger's queue
#                          of 30 drops messages silently when the VM is slow)
#   make bench-hil         real-time latency and lockstep throughput, in the VM / on host vcan
#
# Objects of everything under hil_plant/ compile into $(B)/obj/hil_plant/ (see
# hil_plant/module.mk), so $(B)/hil_plant is free for the program.
# HIL pytest tests live in tests/hil/ (run by `make test` through tests/run_tests.py).
# hil_plant/module.mk includes this file.

# SocketCAN, the stop signal, the lateness histogram and SCHED_FIFO come from the POSIX
# real-time kit (posix_rt/, shared with rig_ctrl).
HIL_NODE_WARN := -Wconversion -Wdouble-promotion -Wshadow
HIL_NODE_OBJ_DIR := $(HIL_PLANT_OBJ_DIR)/node
HIL_NODE_LIB_OBJ := $(HIL_NODE_OBJ_DIR)/node.o
HIL_NODE_BIN_OBJ := $(HIL_NODE_OBJ_DIR)/main.o

$(HIL_NODE_OBJ_DIR)/%.o: EXTRA_CFLAGS += $(HIL_NODE_WARN)
$(HIL_NODE_OBJ_DIR)/%.o: INCLUDES += $(FW_PROTOCOL_INCLUDES)
$(HIL_NODE_OBJ_DIR)/main.o $(HIL_NODE_OBJ_DIR)/lcm_logger.o: INCLUDES += $(POSIX_RT_INCLUDES)
$(HIL_NODE_OBJ_DIR)/main.o $(HIL_NODE_OBJ_DIR)/lcm_logger.o: INCLUDES += $(LCM_CFLAGS)
$(HIL_NODE_OBJ_DIR)/main.o $(HIL_NODE_OBJ_DIR)/lcm_logger.o: INCLUDES += $(CLI_ARGS_INCLUDES)
$(HIL_NODE_LIB_OBJ) $(HIL_NODE_OBJ_DIR)/main.o: | $(B)/gen/firmware/rigcan.h
$(HIL_NODE_OBJ_DIR)/main.o $(HIL_NODE_OBJ_DIR)/lcm_logger.o: | $(B)/gen/lcm/.stamp

$(B)/libhil_node.a: $(HIL_NODE_LIB_OBJ)
	$(archive)

$(B)/hil_plant: $(HIL_NODE_BIN_OBJ) $(B)/libhil_node.a $(B)/libhil_plant.a \
    $(B)/libfirmware_protocol.a $(B)/liblcm_types.a $(B)/libposix_rt.a $(CLI_ARGS_LIB)
	@# a build made before the node moved to hil_plant/node/ has folders here and in hil_node/
	@if [ -d $@ ]; then rm -rf $@ $(B)/hil_node $(B)/tests/hil_node $(B)/tests/c/hil_node; fi
	$(link_c)
$(B)/hil_plant: EXTRA_LDFLAGS += $(LCM_LDFLAGS)
LDLIBS_hil_plant := -llcm

$(B)/hil_lcm_logger: $(HIL_NODE_OBJ_DIR)/lcm_logger.o $(B)/libposix_rt.a $(CLI_ARGS_LIB)
	$(link_c)
$(B)/hil_lcm_logger: EXTRA_LDFLAGS += $(LCM_LDFLAGS)
LDLIBS_hil_lcm_logger := -llcm

LIBS += $(B)/libhil_node.a
BINS += $(B)/hil_plant $(B)/hil_lcm_logger

# ---- unit tests (Unity) ----
$(B)/tests/c/plant_node/%.o: EXTRA_CFLAGS += $(HIL_NODE_WARN)
$(B)/tests/c/plant_node/%.o: INCLUDES += -Ihil_plant/node $(HIL_PLANT_INCLUDES) \
    $(FW_PROTOCOL_INCLUDES) $(UNITY_INCLUDES)
$(B)/tests/c/plant_node/test_plant_node.o: | $(B)/gen/firmware/rigcan.h $(UNITY_SRC)

$(B)/tests/plant_node/test_plant_node: $(B)/tests/c/plant_node/test_plant_node.o \
    $(B)/libhil_node.a $(B)/libfirmware_protocol.a $(UNITY_OBJ)
	@mkdir -p $(@D)
	$(CC) $(BASE_LDFLAGS) $(EXTRA_LDFLAGS) -o $@ $(filter %.o %.a,$^) $(LDLIBS)

C_TESTS += $(B)/tests/plant_node/test_plant_node

# ---- HIL: everything the in-VM tests run ----
HIL_PROGRAMS = $(filter $(B)/hil_plant $(B)/hil_lcm_logger $(B)/rig_ctrl,$(BINS))
TEST_EXTRA_TARGETS += $(HIL_PROGRAMS)

.PHONY: hil-node bench-hil
## hil-node: the HIL plant node and its unit test
hil-node: $(B)/hil_plant $(B)/hil_lcm_logger $(B)/tests/plant_node/test_plant_node

## bench-hil: real-time loop latency and lockstep throughput of the HIL rig
bench-hil: $(BOOTSTRAP_STAMP)
	@$(MAKE) --no-print-directory $(HIL_PROGRAMS)
	@.venv/bin/rig hil bench
