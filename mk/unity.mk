# Unity (ThrowTheSwitch), the framework of every C unit test (tests/c/**).
#
# Debian ships Unity inside the cjson source package; scripts/third_party/fetch_unity.sh
# (run by scripts/bootstrap.sh, and by make when the files are missing) unpacks its four
# files into $(UNITY_DIR), shared by every build variant; nothing of it is in the tree.
#
# For a component's tests:
#   $(B)/tests/c/<part>/%.o: INCLUDES += $(UNITY_INCLUDES)
#   $(TEST_OBJS): | $(UNITY_SRC)                 (the headers exist before the compile)
#   link $(UNITY_OBJ) into each test binary      (it holds main's UnityBegin/UnityEnd, ...)
# A test file: #include "unity.h", static void test_x(void), main = UNITY_BEGIN(); RUN_TEST
# (test_x); ...; return UNITY_END(); setUp/tearDown are optional (weak stubs in unity.c).
# tests/run_tests.py counts one result per RUN_TEST from Unity's output.
#
# 64-bit integer asserts everywhere (TEST_ASSERT_EQUAL_INT64 also on 32-bit targets); stdout is
# flushed after every case, so a crash still shows the cases before it.

UNITY_DIR      := build/third_party/unity
UNITY_SRC      := $(UNITY_DIR)/src/unity.c
UNITY_DEFINES  := -DUNITY_SUPPORT_64 -DUNITY_USE_FLUSH_STDOUT
UNITY_INCLUDES := -isystem $(UNITY_DIR)/src $(UNITY_DEFINES)
UNITY_OBJ      := $(B)/third_party/unity/unity.o
# unity.c is third-party: the standard and the sanitizers, not our warning set.
UNITY_CFLAGS    = $(CSTD) $(OPT_FLAGS) $(SAN_FLAGS) $(UNITY_DEFINES) -w

$(UNITY_SRC): scripts/third_party/fetch_unity.sh
	scripts/third_party/fetch_unity.sh $(UNITY_DIR)
	@touch $@

$(UNITY_OBJ): $(UNITY_SRC)
	@mkdir -p $(@D)
	$(CC) $(UNITY_CFLAGS) -c $< -o $@
