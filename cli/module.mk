# cli: checked command-line numbers and outputs, and the one exit-code table (cli_args.h),
# shared by every C program of the rig (hil_plant tools, rig_sil, rig_ctrl, the plant node).
#
#   $(B)/libcli_args.a     link it; INCLUDES += $(CLI_ARGS_INCLUDES)

CLI_ARGS_INCLUDES := -Icli
CLI_ARGS_LIB      := $(B)/libcli_args.a

$(B)/cli/%.o: EXTRA_CFLAGS += -Wconversion -Wdouble-promotion -Wshadow

$(B)/libcli_args.a: $(B)/cli/cli_args.o
	$(archive)

LIBS += $(B)/libcli_args.a

# sources for the format and lint checks
C_SOURCE_DIRS += cli
