# Top-level build of the adaptive-rotor HIL rig. `make help` lists the targets (from the
# "## target: what it does" comments here and in every module.mk).
#
# Every component adds itself through its own module.mk (sources, binaries, tests, and its
# source folders for the format and lint checks); this file only holds the shared rules.
# Variants are built by calling make again with another B:
#   B=build        normal build (gcc, -O2 -g)
#   B=build/asan   the same code with AddressSanitizer + UndefinedBehaviorSanitizer (SAN=1)

B   ?= build
SAN ?= 0
CC  ?= gcc
ifeq ($(origin CC),default)
CC := gcc
endif

PYTHON := .venv/bin/python
BOOTSTRAP_STAMP := .venv/.bootstrap-stamp

.DEFAULT_GOAL := all
.PHONY: all test test-unit test-sil test-hil demo demo-sil demo-sim format bootstrap asan \
    clean help
.DELETE_ON_ERROR:

include mk/rules.mk
include mk/unity.mk

# Components register into these lists. C_SOURCE_DIRS / PY_SOURCE_DIRS: the folders that
# `make format`, the format check and ruff cover (each component adds its own; the test tree
# and the scripts are here).
BINS :=
LIBS :=
C_TESTS :=
C_SOURCE_DIRS := tests
PY_SOURCE_DIRS := tests scripts
include $(wildcard */module.mk)
C_FORMAT_FILES = $(shell find $(C_SOURCE_DIRS) -name '*.[ch]' 2>/dev/null)

$(B)/compile_commands.json: $(BINS) $(LIBS) $(C_TESTS)
	$(write_compile_db)

all: | $(BOOTSTRAP_STAMP)
all: $(BINS) $(LIBS) $(C_TESTS) $(B)/compile_commands.json

## bootstrap: Debian packages, .venv, VM kernel (idempotent; called by the targets below)
bootstrap:
	@scripts/bootstrap.sh

$(BOOTSTRAP_STAMP): requirements.txt scripts/bootstrap.sh $(wildcard host_tools/pyproject.toml)
	@scripts/bootstrap.sh

## asan: the same binaries and tests with sanitizers in build/asan
asan:
	@$(MAKE) --no-print-directory B=build/asan SAN=1 all

## test: every tier (unit, SIL, HIL), ending in one summary line "N passed, N failed"
## test-unit: C unit tests (+ sanitizers), format, ruff, Python unit tests (minutes; no VM, no closed-loop runs)
## test-sil: closed-loop SIL and plant runs, the paper pipeline, emulated PowerPC/Cortex-M4F
## test-hil: everything over real SocketCAN (boots the VM where the kernel has no CAN)
TEST_RUNNER = $(PYTHON) tests/run_tests.py --build $(B) --asan-build $(B)/asan \
    --c-tests "$(C_TESTS)" --c-dirs "$(C_SOURCE_DIRS)" --py-dirs "$(PY_SOURCE_DIRS)" \
    $(TEST_RUNNER_ARGS)
test test-unit test-sil test-hil: bootstrap
	@$(MAKE) --no-print-directory all
	@$(MAKE) --no-print-directory asan
	@$(MAKE) --no-print-directory test-extra-targets
	@$(TEST_RUNNER) --tier $(if $(filter test,$@),all,$(@:test-%=%))

# print-VAR: the value of a make variable (tests/run_tests.py asks for the lists it needs)
print-%:
	@echo '$($*)'

## test-extra-targets: hook for component test prerequisites (cross builds etc.)
.PHONY: test-extra-targets
test-extra-targets: $(TEST_EXTRA_TARGETS)

## demo: the main job. Three lockstep HIL ramp-ups 0->20 Hz in 25 s over real SocketCAN
## (host vcan, or the VM when the kernel has no CAN), logs under out/demo/, report
## out/demo/report.html. demo-sil / demo-sim: the same report from the closed-loop SIL
## runner / the open-loop plant runner, without a bus (seconds instead of minutes).
demo: bootstrap
	@$(MAKE) --no-print-directory all test-extra-targets
	@.venv/bin/rig demo --source hil --out out/demo

demo-sil: bootstrap
	@$(MAKE) --no-print-directory all test-extra-targets
	@.venv/bin/rig demo --source sil --out out/demo-sil

demo-sim: bootstrap
	@$(MAKE) --no-print-directory all test-extra-targets
	@.venv/bin/rig demo --source sim --out out/demo-sim

## format: clang-format (C) and ruff format + fix (Python) over every component's sources
format: $(BOOTSTRAP_STAMP)
	clang-format -i $(C_FORMAT_FILES)
	$(PYTHON) -m ruff format $(PY_SOURCE_DIRS)
	$(PYTHON) -m ruff check --fix $(PY_SOURCE_DIRS)

## clean: remove build/
clean:
	rm -rf build

## help: this list
help:
	@awk 'FNR == 1 { file = FILENAME } /^## [a-zA-Z0-9_-]+:/ { sub(/^## /, ""); \
	    printf "  make %s\n", $$0; next } /^## / { sub(/^## /, ""); printf "        %s\n", $$0 }' \
	    $(filter Makefile %.mk,$(MAKEFILE_LIST))
