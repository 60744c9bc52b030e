# Shared compile rules. Sources compile out of tree: foo/bar.c -> $(B)/foo/bar.o.
# Each compile also writes $(B)/foo/bar.o.ccj, one entry of compile_commands.json.
#
# Per-component flags use pattern-specific variables, e.g. in firmware/module.mk:
#   $(B)/firmware/%.o: EXTRA_CFLAGS += -Wconversion -Wdouble-promotion

CSTD       := -std=c11
WARN_FLAGS := -Wall -Wextra -Werror
OPT_FLAGS  := -O2 -g
DEP_FLAGS   = -MMD -MP
ifeq ($(SAN),1)
SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
OPT_FLAGS := -O1 -g
else
SAN_FLAGS :=
endif

BASE_CFLAGS  = $(CSTD) $(WARN_FLAGS) $(OPT_FLAGS) $(SAN_FLAGS) -D_POSIX_C_SOURCE=200809L
BASE_LDFLAGS = $(SAN_FLAGS)

# compile_c: the one C compile rule (source may be in the tree or generated under $(B)).
define compile_c
	@mkdir -p $(@D)
	$(CC) $(BASE_CFLAGS) $(EXTRA_CFLAGS) $(INCLUDES) $(DEP_FLAGS) -c $< -o $@
	@printf '{"directory": "%s", "file": "%s", "command": "%s"},\n' \
	    "$(CURDIR)" "$<" "$(CC) $(BASE_CFLAGS) $(EXTRA_CFLAGS) $(INCLUDES) -c $< -o $@" > $@.ccj
endef

$(B)/%.o: %.c
	$(compile_c)

# A component whose build/<name> is a program compiles into $(B)/obj/<name>/ instead.
$(B)/obj/%.o: %.c
	$(compile_c)

# Generated sources live under $(B)/gen and compile next to themselves.
$(B)/gen/%.o: $(B)/gen/%.c
	$(compile_c)

# link_c: link $^ (objects and static libraries) into $@.
define link_c
	@mkdir -p $(@D)
	$(CC) $(BASE_LDFLAGS) $(EXTRA_LDFLAGS) -o $@ $(filter %.o %.a,$^) $(LDLIBS_$(notdir $@)) $(LDLIBS)
endef

# archive: build a static library $@ from the objects in $^.
define archive
	@mkdir -p $(@D)
	@rm -f $@
	ar rcs $@ $(filter %.o,$^)
endef

LDLIBS := -lm

# Other variants build into subfolders of build/; each has its own database.
VARIANT_DIRS := $(B)/asan $(B)/ppc $(B)/cortex-m4f
find_own = find $(B) \( $(foreach d,$(VARIANT_DIRS),-path $(d) -o) -false \) -prune -o -name '$(1)' -print
# The compile_commands.json rule is in the top Makefile, after the modules have filled
# BINS/LIBS/C_TESTS (here they are still empty: the database was never remade).
# Entries whose source is gone (a file moved; its old object is still in the build folder)
# are left out.
define write_compile_db
	@mkdir -p $(@D)
	@(echo '['; for f in $$($(call find_own,*.o.ccj) | sort); do \
	    src=$$(sed -n 's/^{"directory": "[^"]*", "file": "\([^"]*\)".*/\1/p' $$f); \
	    [ -e "$$src" ] && cat $$f; done | sed '$$ s/,$$//'; echo ']') > $@
endef

-include $(shell find $(B) -name '*.d' 2>/dev/null)
