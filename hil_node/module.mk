# hil_node: the HIL plant as a SocketCAN node (build/hil_plant_node) and the HIL test hooks.
#
#   $(B)/libhil_node.a     node.c: DBC frames <-> plant I/O, tick/lockstep logic (no OS header)
#   $(B)/hil_plant_node    the node program: plant library + CAN socket + LCM ground truth
#   $(B)/hil_lcm_logger    LCM logger with a deep queue and loss report (lcm-logger's queue
#                          of 30 drops messages silently when the VM is slow)
#   make bench-hil         real-time latency and lockstep throughput, in the VM / on host vcan
#
# The binary is not called build/hil_plant because build/hil_plant/ is the object folder of
# the plant library (the generic rule maps hil_plant/src/x.c to build/hil_plant/src/x.o).
# HIL pytest tests live in tests/hil/ (run by `make test` through tests/run_tests.py).

# SocketCAN goes through the firmware's Linux adapter (firmware/boards/linux/can_linux.c, one
# adapter for rig_ctrl and the plant node; it compiles with the firmware's flags).
HIL_NODE_WARN := -Wconversion -Wdouble-promotion -Wshadow
HIL_NODE_LIB_OBJ := $(B)/hil_node/node.o
HIL_NODE_BIN_OBJ := $(B)/hil_node/main.o $(B)/hil_node/stop_signal.o

$(B)/hil_node/%.o: EXTRA_CFLAGS += $(HIL_NODE_WARN)
$(B)/hil_node/%.o: INCLUDES += -Ihil_plant/include $(FW_PROTOCOL_INCLUDES)
$(B)/hil_node/main.o: INCLUDES += $(FW_CAN_LINUX_INCLUDES)
$(B)/hil_node/main.o $(B)/hil_node/lcm_logger.o: INCLUDES += $(LCM_CFLAGS)
$(HIL_NODE_LIB_OBJ) $(B)/hil_node/main.o: | $(B)/gen/firmware/rigcan.h
$(B)/hil_node/main.o $(B)/hil_node/lcm_logger.o: | $(B)/gen/lcm/.stamp

$(B)/libhil_node.a: $(HIL_NODE_LIB_OBJ)
	$(archive)

$(B)/hil_plant_node: $(HIL_NODE_BIN_OBJ) $(FW_CAN_LINUX_OBJ) $(B)/libhil_node.a \
    $(B)/libhil_plant.a $(B)/libfirmware_protocol.a $(B)/liblcm_types.a
	$(link_c)
$(B)/hil_plant_node: EXTRA_LDFLAGS += $(LCM_LDFLAGS)
LDLIBS_hil_plant_node := -llcm

$(B)/hil_lcm_logger: $(B)/hil_node/lcm_logger.o $(B)/hil_node/stop_signal.o
	$(link_c)
$(B)/hil_lcm_logger: EXTRA_LDFLAGS += $(LCM_LDFLAGS)
LDLIBS_hil_lcm_logger := -llcm
BINS += $(B)/hil_lcm_logger

LIBS += $(B)/libhil_node.a
# The node needs the plant library; until hil_plant/ registers it, build the rest only.
ifneq ($(wildcard hil_plant/module.mk),)
BINS += $(B)/hil_plant_node
endif

# ---- unit tests (Unity) ----
$(B)/tests/c/hil_node/%.o: EXTRA_CFLAGS += $(HIL_NODE_WARN)
$(B)/tests/c/hil_node/%.o: INCLUDES += -Ihil_node -Ihil_plant/include $(FW_PROTOCOL_INCLUDES) \
    $(UNITY_INCLUDES)
$(B)/tests/c/hil_node/test_hil_node.o: | $(B)/gen/firmware/rigcan.h $(UNITY_SRC)

$(B)/tests/hil_node/test_hil_node: $(B)/tests/c/hil_node/test_hil_node.o $(B)/libhil_node.a \
    $(B)/libfirmware_protocol.a $(UNITY_OBJ)
	@mkdir -p $(@D)
	$(CC) $(BASE_LDFLAGS) $(EXTRA_LDFLAGS) -o $@ $(filter %.o %.a,$^) $(LDLIBS)

C_TESTS += $(B)/tests/hil_node/test_hil_node

# ---- HIL: everything the in-VM tests run ----
HIL_PROGRAMS = $(filter $(B)/hil_plant_node $(B)/hil_lcm_logger $(B)/rig_ctrl,$(BINS))
TEST_EXTRA_TARGETS += $(HIL_PROGRAMS)

.PHONY: hil-node bench-hil
## hil-node: the HIL plant node and its unit test
hil-node: $(B)/hil_plant_node $(B)/hil_lcm_logger $(B)/tests/hil_node/test_hil_node

## bench-hil: real-time loop latency and lockstep throughput of the HIL rig
bench-hil: $(BOOTSTRAP_STAMP)
	@$(MAKE) --no-print-directory $(HIL_PROGRAMS)
	@$(PYTHON) scripts/hil/bench.py
