# Top-level build of the adaptive-rotor HIL rig.
#
#   make            build all C code into build/ (+ build/compile_commands.json)
#   make test       the single test command: every suite, one summary line "N passed, N failed"
#   make demo       the main job: HIL ramp-ups, logs, analysis, out/demo/report.html
#   make format     apply clang-format (C) and ruff format (Python)
#
# Every component adds itself through its own module.mk (sources, binaries, tests); this file
# only holds the shared rules. Variants are built by calling make again with another B:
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
.PHONY: all test demo demo-sil demo-sim format bootstrap asan clean help
.DELETE_ON_ERROR:

include mk/rules.mk
include mk/unity.mk

# Components register into these lists.
BINS :=
LIBS :=
C_TESTS :=
PY_TEST_DIRS :=
include $(wildcard */module.mk)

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

## test: everything, ending in one summary line
test: bootstrap
	@$(MAKE) --no-print-directory all
	@$(MAKE) --no-print-directory asan
	@$(MAKE) --no-print-directory test-extra-targets
	@$(PYTHON) tests/run_tests.py --build build --asan-build build/asan \
	    --c-tests "$(C_TESTS)" $(TEST_RUNNER_ARGS)

## test-extra-targets: hook for component test prerequisites (cross builds etc.)
.PHONY: test-extra-targets
test-extra-targets: $(TEST_EXTRA_TARGETS)

## demo: the main job. Three lockstep HIL ramp-ups 0->20 Hz in 25 s over real SocketCAN
## (host vcan, or the VM when the kernel has no CAN), logs under out/demo/, report
## out/demo/report.html. demo-sil / demo-sim: the same report from the closed-loop SIL
## runner / the open-loop plant runner, without a bus (seconds instead of minutes).
demo: bootstrap
	@$(MAKE) --no-print-directory all test-extra-targets
	@scripts/hil/run --run demo/vm -- .venv/bin/rig demo --source hil --out out/demo

demo-sil: bootstrap
	@$(MAKE) --no-print-directory all test-extra-targets
	@.venv/bin/rig demo --source sil --out out/demo-sil

demo-sim: bootstrap
	@$(MAKE) --no-print-directory all test-extra-targets
	@.venv/bin/rig demo --source sim --out out/demo-sim

format: $(BOOTSTRAP_STAMP)
	clang-format -i $(C_FORMAT_FILES)
	$(PYTHON) -m ruff format host_tools tests scripts
	$(PYTHON) -m ruff check --fix host_tools tests scripts

clean:
	rm -rf build

help:
	@sed -n '1,20p' Makefile
