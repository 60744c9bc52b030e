# firmware: the rig controller. Portable core + protocol (no OS header, no malloc), the CAN
# codec generated from firmware/rig.dbc at build time, boards, SIL runner, cross builds.
#
#   $(B)/gen/firmware/rigcan.{c,h}   cantools generate_c_source output (never committed)
#   $(B)/libfirmware_protocol.a      codec + E2E (CRC-8, alive counter, rx validation)
#                                    -- the HIL plant node links this too
#   $(B)/libfirmware_core.a          controller core (needs libfirmware_protocol.a)
#
# For other components: INCLUDES += $(FW_PROTOCOL_INCLUDES) and make objects that include
# rigcan.h depend (order-only) on $(B)/gen/firmware/rigcan.h.

FW_DBC      := firmware/rig.dbc
FW_GEN      := $(B)/gen/firmware
FW_GEN_C    := $(FW_GEN)/rigcan.c
FW_GEN_H    := $(FW_GEN)/rigcan.h
FW_WARN     := -Wconversion -Wdouble-promotion -Wshadow -Wpedantic
FW_PROTOCOL_INCLUDES = -Ifirmware/protocol -I$(B)/gen/firmware
FW_INCLUDES = -Ifirmware/core -Ifirmware/node $(FW_PROTOCOL_INCLUDES)
CANTOOLS    := .venv/bin/cantools
FW_CANTOOLS_ARGS := generate_c_source --database-name rigcan --use-float --use-round

# One cantools run writes both files (grouped target).
$(FW_GEN_C) $(FW_GEN_H) &: $(FW_DBC) | $(BOOTSTRAP_STAMP)
	@mkdir -p $(FW_GEN)
	$(CANTOOLS) $(FW_CANTOOLS_ARGS) -o $(FW_GEN) $(FW_DBC) >/dev/null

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

FW_CORE_SRC := $(wildcard firmware/core/*.c) $(wildcard firmware/node/*.c)
FW_CORE_OBJ := $(FW_CORE_SRC:%.c=$(B)/%.o)
$(FW_CORE_OBJ): | $(FW_GEN_H)
$(B)/firmware/node/%.o: INCLUDES += -Ifirmware/node

$(B)/libfirmware_core.a: $(FW_CORE_OBJ)
	$(archive)

LIBS += $(B)/libfirmware_core.a

# ---- unit tests (cmocka): tests/c/firmware/test_fw_<module>.c -> $(B)/tests/firmware/... ----
FW_TEST_SRC  := $(wildcard tests/c/firmware/test_fw_*.c)
FW_TESTS     := $(patsubst tests/c/firmware/%.c,$(B)/tests/firmware/%,$(FW_TEST_SRC))
$(B)/tests/c/firmware/%.o: EXTRA_CFLAGS += -Wconversion -Wdouble-promotion
$(B)/tests/c/firmware/%.o: INCLUDES += $(FW_INCLUDES)
$(FW_TEST_SRC:%.c=$(B)/%.o): | $(FW_GEN_H)

$(B)/tests/firmware/%: $(B)/tests/c/firmware/%.o $(B)/libfirmware_core.a $(B)/libfirmware_protocol.a
	@mkdir -p $(@D)
	$(CC) $(BASE_LDFLAGS) $(EXTRA_LDFLAGS) -o $@ $(filter %.o %.a,$^) -lcmocka $(LDLIBS)

C_TESTS += $(FW_TESTS)

.PHONY: firmware
## firmware: every firmware target of the host build
firmware: $(B)/libfirmware_protocol.a $(B)/libfirmware_core.a $(FW_TESTS)

# ---- rig_sil: controller node + plant library in one process (needs hil_plant) ----
$(B)/firmware/sil/%.o: INCLUDES += -Ihil_plant/include
$(B)/firmware/sil/rig_sil.o: | $(FW_GEN_H)
$(B)/rig_sil: $(B)/firmware/sil/rig_sil.o $(B)/libfirmware_core.a $(B)/libfirmware_protocol.a \
    $(B)/libhil_plant.a
	$(link_c)
BINS += $(B)/rig_sil

# ---- rig_ctrl: the Linux/SocketCAN board ----
$(B)/firmware/boards/linux/%.o: INCLUDES += -Ifirmware/boards/linux
$(B)/firmware/boards/linux/rig_ctrl.o: | $(FW_GEN_H)
$(B)/rig_ctrl: $(B)/firmware/boards/linux/rig_ctrl.o $(B)/firmware/boards/linux/can_linux.o \
    $(B)/libfirmware_core.a $(B)/libfirmware_protocol.a
	$(link_c)
BINS += $(B)/rig_ctrl
firmware: $(B)/rig_ctrl $(B)/rig_sil
