# lcm_types: LCM message definitions, generated at build time (never committed) with the
# lcm-gen of the pinned `lcm` wheel in .venv, so C and Python use one LCM version.
#
#   $(B)/gen/lcm/rig_<type>.c            generated C, compiled into $(B)/liblcm_types.a
#   $(B)/gen/lcm/lcm_types/rig_<type>.h  its headers: #include "lcm_types/rig_plant_truth_t.h"
#   $(B)/gen/python/rig/                 generated Python package `rig` (rig_host loads it)
#   $(B)/gen/java/rig/*.java             generated Java (package `rig`), compiled with javac
#   $(B)/lcm_types/rig_lcm_types.jar     those classes: put it on lcm-spy's CLASSPATH so it
#                                        decodes our channels (scripts/lcm-spy does that)
#
# For other components (this file is included after firmware/ and hil_plant/, so use the
# variables only where make expands late -- recipes and pattern-specific variables -- or
# write the literal paths, which are stable):
#   LCM_CFLAGS         -I for the generated headers and liblcm's headers (-isystem: liblcm's
#                      own headers do not pass -Wconversion)
#   LCM_LDFLAGS        -L and -rpath for liblcm.so; LCM_LDLIBS = -llcm
#   LCM_TYPES_LIB      $(B)/liblcm_types.a
#   LCM_TYPES_STAMP    $(B)/gen/lcm/.stamp -- make your objects that include the headers
#                      depend on it (order-only is enough: | $(B)/gen/lcm/.stamp)
# Example (hil_plant/node/module.mk):
#   $(B)/obj/hil_plant/node/main.o: INCLUDES += $(LCM_CFLAGS)
#   $(B)/obj/hil_plant/node/main.o: | $(B)/gen/lcm/.stamp
#   $(B)/hil_plant: ... $(B)/liblcm_types.a
#   $(B)/hil_plant: EXTRA_LDFLAGS += $(LCM_LDFLAGS)
#   LDLIBS_hil_plant := -llcm

LCM_PREFIX := $(patsubst %/include/lcm/lcm.h,%,$(firstword \
    $(wildcard $(CURDIR)/.venv/lib/python3*/site-packages/include/lcm/lcm.h)))
ifeq ($(LCM_PREFIX),)
# Not bootstrapped yet: the path the pinned wheel installs to on Debian bookworm.
LCM_PREFIX := $(CURDIR)/.venv/lib/python3.11/site-packages
endif
LCM_GEN := .venv/bin/lcm-gen

LCM_CFLAGS      = -I$(B)/gen/lcm -isystem $(LCM_PREFIX)/include
LCM_LDFLAGS     = -L$(LCM_PREFIX)/lib -Wl,-rpath,$(LCM_PREFIX)/lib
LCM_LDLIBS      = -llcm
LCM_TYPES_LIB   = $(B)/liblcm_types.a
LCM_TYPES_STAMP = $(B)/gen/lcm/.stamp

LCM_TYPES_SRC  := $(sort $(wildcard lcm_types/*.lcm))
LCM_TYPES_NAMES := $(patsubst lcm_types/%.lcm,rig_%,$(LCM_TYPES_SRC))
LCM_TYPES_C    := $(patsubst %,$(B)/gen/lcm/%.c,$(LCM_TYPES_NAMES))
LCM_TYPES_H    := $(patsubst %,$(B)/gen/lcm/lcm_types/%.h,$(LCM_TYPES_NAMES))
LCM_TYPES_O    := $(LCM_TYPES_C:.c=.o)
LCM_PY_STAMP   := $(B)/gen/python/rig/__init__.py

# Regenerate everything when any .lcm changes; the stamp is written first so the generated
# files are newer than it and the empty rule below never fires again.
$(B)/gen/lcm/.stamp: $(LCM_TYPES_SRC) | $(BOOTSTRAP_STAMP)
	@rm -rf $(B)/gen/lcm.tmp && mkdir -p $(B)/gen/lcm.tmp/lcm_types
	$(LCM_GEN) --c --c-cpath $(B)/gen/lcm.tmp --c-hpath $(B)/gen/lcm.tmp/lcm_types \
	    --cinclude lcm_types $(LCM_TYPES_SRC)
	@rm -rf $(B)/gen/lcm && mv $(B)/gen/lcm.tmp $(B)/gen/lcm
	@touch $@ && touch $(LCM_TYPES_C) $(LCM_TYPES_H)

$(LCM_TYPES_C) $(LCM_TYPES_H): $(B)/gen/lcm/.stamp
	@:

$(B)/gen/lcm/%.o: INCLUDES += -I$(B)/gen/lcm -isystem $(LCM_PREFIX)/include

$(B)/liblcm_types.a: $(LCM_TYPES_O)
	$(archive)

$(LCM_PY_STAMP): $(LCM_TYPES_SRC) | $(BOOTSTRAP_STAMP)
	@rm -rf $(B)/gen/python.tmp && mkdir -p $(B)/gen/python.tmp
	$(LCM_GEN) --python --ppath $(B)/gen/python.tmp $(LCM_TYPES_SRC)
	@mkdir -p $(B)/gen/python && rm -rf $(B)/gen/python/rig
	@mv $(B)/gen/python.tmp/rig $(B)/gen/python/rig && rm -rf $(B)/gen/python.tmp

.PHONY: lcm-types
## lcm-types: generate C (and its library), Python and Java (jar) from lcm_types/*.lcm
lcm-types: $(B)/liblcm_types.a $(LCM_PY_STAMP) $(B)/lcm_types/rig_lcm_types.jar

LIBS += $(B)/liblcm_types.a
TEST_EXTRA_TARGETS += $(LCM_PY_STAMP)

# C/Python agreement: a C program prints encodings that tests/python/host_tools compares with
# the Python encoding of the same values (built before pytest runs).
$(B)/tests/c/lcm_types/%.o: INCLUDES += -I$(B)/gen/lcm -isystem $(LCM_PREFIX)/include
$(B)/tests/c/lcm_types/lcm_vectors.o: | $(B)/gen/lcm/.stamp
$(B)/tests/lcm_types/lcm_vectors: $(B)/tests/c/lcm_types/lcm_vectors.o $(B)/liblcm_types.a
	@mkdir -p $(@D)
	$(CC) $(BASE_LDFLAGS) -o $@ $(filter %.o %.a,$^) -L$(LCM_PREFIX)/lib \
	    -Wl,-rpath,$(LCM_PREFIX)/lib -llcm $(LDLIBS)
TEST_EXTRA_TARGETS += $(B)/tests/lcm_types/lcm_vectors

# Java: the same lcm-gen, compiled against the wheel's lcm.jar into one jar. lcm-spy and
# lcm-logplayer-gui find message classes by fingerprint over the jars on their CLASSPATH
# (lcm.spy.LCMTypeDatabase); without this jar they list our channels undecoded. The JDK
# (javac, jar) comes from scripts/bootstrap.sh (default-jdk-headless). Bytecode release 11,
# so any JRE >= 11 can load it; a fixed entry date keeps the jar the same bits per input.
# Warnings are errors except redundant casts, which lcm-gen writes for fixed-size arrays.
LCM_JAVA_JAR     := $(LCM_PREFIX)/share/java/lcm.jar
LCM_TYPES_JAR    := $(B)/lcm_types/rig_lcm_types.jar
LCM_JAVAC        := javac
LCM_JAR_TOOL     := jar
JAVA_RELEASE     := 11

$(LCM_TYPES_JAR): $(LCM_TYPES_SRC) lcm_types/module.mk | $(BOOTSTRAP_STAMP)
	@command -v $(LCM_JAVAC) >/dev/null && command -v $(LCM_JAR_TOOL) >/dev/null || { echo \
	    "lcm_types: javac/jar not found: install the JDK (scripts/bootstrap.sh:" \
	    "default-jdk-headless)" >&2; exit 1; }
	@rm -rf $(B)/gen/java.tmp && mkdir -p $(B)/gen/java.tmp/classes
	$(LCM_GEN) --java --jpath $(B)/gen/java.tmp $(LCM_TYPES_SRC)
	$(LCM_JAVAC) --release $(JAVA_RELEASE) -Xlint:all,-cast -Werror -cp $(LCM_JAVA_JAR) \
	    -d $(B)/gen/java.tmp/classes $(B)/gen/java.tmp/rig/*.java
	@mkdir -p $(@D)
	$(LCM_JAR_TOOL) --create --date=2000-01-01T00:00:00Z --file $@.tmp -C $(B)/gen/java.tmp/classes .
	@mv $@.tmp $@ && rm -rf $(B)/gen/java && mv $(B)/gen/java.tmp $(B)/gen/java

# LogDecodeCheck: decodes a log headless the way lcm-spy does (lcm_types/java/, used by
# `scripts/lcm-spy --check LOG` and tests/python/lcm_types/).
LCM_JAVA_CHECK := $(B)/lcm_types/check/LogDecodeCheck.class
$(LCM_JAVA_CHECK): lcm_types/java/LogDecodeCheck.java | $(BOOTSTRAP_STAMP)
	@command -v $(LCM_JAVAC) >/dev/null || { echo "lcm_types: javac not found: install the" \
	    "JDK (scripts/bootstrap.sh: default-jdk-headless)" >&2; exit 1; }
	@mkdir -p $(@D)
	$(LCM_JAVAC) --release $(JAVA_RELEASE) -Xlint:all -Werror -cp $(LCM_JAVA_JAR) -d $(@D) $<

.PHONY: lcm-types-java
## lcm-types-java: Java classes of lcm_types/*.lcm in $(B)/lcm_types/rig_lcm_types.jar
lcm-types-java: $(LCM_TYPES_JAR) $(LCM_JAVA_CHECK)

ifeq ($(SAN),0)
all: $(LCM_TYPES_JAR) $(LCM_JAVA_CHECK) $(LCM_PY_STAMP)
endif
TEST_EXTRA_TARGETS += $(B)/lcm_types/rig_lcm_types.jar $(B)/lcm_types/check/LogDecodeCheck.class
