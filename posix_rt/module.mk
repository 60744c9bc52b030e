# posix_rt: the small POSIX real-time kit of the rig's Linux programs (rig_ctrl, the plant
# node hil_plant, hil_lcm_logger). One header per part; the header is the manual.
#
#   can_linux.h     SocketCAN adapter: raw socket, kernel filters, SO_RXQ_OVFL drop count,
#                   error frames, non-blocking send/receive/wait; every call returns -errno
#   stop_signal.h   SIGINT/SIGTERM set a flag the loop reads between two steps
#   rt_hist.h       wake-up lateness histogram (1 us bins, exact max, percentiles)
#   rt_setup.h      SCHED_FIFO + mlockall with one-line warnings, monotonic clock helpers
#
#   $(B)/libposix_rt.a   link it; INCLUDES += $(POSIX_RT_INCLUDES)

POSIX_RT_INCLUDES := -Iposix_rt
POSIX_RT_LIB      := $(B)/libposix_rt.a
POSIX_RT_OBJ      := $(patsubst %.c,$(B)/%.o,$(wildcard posix_rt/*.c))

$(B)/posix_rt/%.o: EXTRA_CFLAGS += -Wconversion -Wdouble-promotion -Wshadow -Wpedantic

$(POSIX_RT_LIB): $(POSIX_RT_OBJ)
	$(archive)

LIBS += $(POSIX_RT_LIB)

# sources for the format and lint checks
C_SOURCE_DIRS += posix_rt

# ---- unit tests (Unity) ----
$(B)/tests/c/posix_rt/%.o: EXTRA_CFLAGS += -Wconversion -Wdouble-promotion -Wshadow
$(B)/tests/c/posix_rt/%.o: INCLUDES += $(POSIX_RT_INCLUDES) $(UNITY_INCLUDES)
$(B)/tests/c/posix_rt/test_rt_hist.o: | $(UNITY_SRC)

$(B)/tests/posix_rt/test_rt_hist: $(B)/tests/c/posix_rt/test_rt_hist.o $(B)/libposix_rt.a \
    $(UNITY_OBJ)
	@mkdir -p $(@D)
	$(CC) $(BASE_LDFLAGS) $(EXTRA_LDFLAGS) -o $@ $(filter %.o %.a,$^) $(LDLIBS)

C_TESTS += $(B)/tests/posix_rt/test_rt_hist
