#!/usr/bin/env python3
"""Run every test suite of the project and print one summary line.

Tiers (--tier; `make test-unit`, `make test-sil`, `make test-hil`; `make test` runs all):
  unit     c, c-asan, format, ruff and the Python unit tests (under a minute)
  sil      c-ppc, c-m4f, fuzz and the pytest tests marked `sil` (closed-loop SIL and plant
           runs, the paper pipeline)
  hil      the pytest tests marked `hil` (real SocketCAN: tests/hil in one VM boot, the rig
           environment's own tests); markers are given by path in tests/conftest.py

Suites, in order:
  c        Unity executables of the normal build (one result per Unity test case)
  c-asan   the same executables built with ASan+UBSan
  c-ppc    the firmware's Unity executables cross-built for PowerPC 750 (32-bit big-endian),
           run under qemu-ppc -cpu 750gx
  c-m4f    the same for an emulated Cortex-M4F with hard float (semihosting, bare metal),
           run under qemu-system-arm -M mps2-an386
  fuzz     each libFuzzer target of tests/fuzz/ (ASan+UBSan) over its committed corpus plus a
           short budget (--fuzz-seconds each; tests/fuzz/run_fuzz.py, `make fuzz` for longer)
  format   clang-format --dry-run -Werror over all C sources
  ruff     ruff check over the Python sources
  pytest   tests/ (Python unit tests, integration and HIL tests)

The last line is "N passed, N failed"; the exit status is non-zero on any failure.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts" / "cross"))
import qemu_m4f  # noqa: E402  (the emulated Cortex-M4F command line)

C_TEST_TIMEOUT_S = 600
# Unity prints one line per test case, "FILE:LINE:NAME:PASS" (or ":FAIL: message",
# ":IGNORE"), then "N Tests N Failures N Ignored" and OK/FAIL.
UNITY_CASE = re.compile(r"([^\s:]+):(\d+):(\w+):(PASS|FAIL|IGNORE)(?::[ ]?(.*))?$", re.MULTILINE)
UNITY_SUMMARY = re.compile(r"^(\d+) Tests (\d+) Failures (\d+) Ignored", re.MULTILINE)
PPC_CPU = "750gx"


@dataclass
class SuiteResult:
    name: str
    passed: int = 0
    failed: int = 0
    failures: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def fail(self, what: str) -> None:
        self.failed += 1
        self.failures.append(what)


def run_unity(binary: Path, suite: SuiteResult, argv: list[str]) -> None:
    """Run one Unity executable (argv: the command that runs it) and add its case counts.

    Passed = cases that printed PASS. Each FAIL is named (binary, case, file:line, message).
    A run that ends without Unity's summary line (a crash, a sanitizer abort, a hang) or
    whose summary disagrees with the case lines, or whose exit status is not 0 while no case
    failed, is one more failure: the exit status alone can fail a suite.
    """
    if not binary.exists():
        suite.fail(f"{binary}: not built")
        return
    env = dict(os.environ)
    env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
    try:
        proc = subprocess.run(
            argv,
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            errors="replace",
            timeout=C_TEST_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        suite.fail(f"{binary}: timed out after {C_TEST_TIMEOUT_S} s")
        return
    out = proc.stdout + proc.stderr
    cases = UNITY_CASE.findall(proc.stdout)
    passed = sum(1 for c in cases if c[3] == "PASS")
    failed = [c for c in cases if c[3] == "FAIL"]
    suite.passed += passed
    for file, line, name, _, message in failed:
        suite.fail(f"{binary.name}: {name} ({file}:{line}: {message.strip()})")
    summary = UNITY_SUMMARY.search(proc.stdout)
    trouble = ""
    if summary is None:
        last = cases[-1][2] if cases else "the first case"
        trouble = f"ended without Unity's summary (exit status {proc.returncode}) after {last}"
    elif int(summary.group(1)) != len(cases) or int(summary.group(2)) != len(failed):
        trouble = f"summary '{summary.group(0)}' disagrees with {len(cases)} case lines"
    elif proc.returncode != 0 and not failed:
        trouble = f"exit status {proc.returncode} without a failed case"
    elif proc.returncode == 0 and failed:
        trouble = "exit status 0 although a case failed"
    if trouble:
        suite.fail(f"{binary}: {trouble}")
    if proc.returncode != 0 or failed or trouble:
        sys.stdout.write(out[-4000:])


def run_check(name: str, cmd: list[str], suite: SuiteResult) -> None:
    """A whole-tree check (formatter, linter) counts as one test."""
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode == 0:
        suite.passed += 1
    else:
        suite.fail(name)
        sys.stdout.write((proc.stdout + proc.stderr)[-6000:])


def run_pytest(args: list[str], junit: Path, suite: SuiteResult) -> None:
    junit.parent.mkdir(parents=True, exist_ok=True)
    junit.unlink(missing_ok=True)
    cmd = [sys.executable, "-m", "pytest", "-q", "-rfE", f"--junitxml={junit}", *args]
    proc = subprocess.run(cmd, cwd=ROOT)
    if not junit.exists():
        suite.fail(f"pytest exited {proc.returncode} without a report")
        return
    root = ET.parse(junit).getroot()
    for case in root.iter("testcase"):
        name = f"{case.get('classname')}::{case.get('name')}"
        if case.find("failure") is not None or case.find("error") is not None:
            suite.fail(name)
        elif case.find("skipped") is None:
            suite.passed += 1
    if proc.returncode not in (0, 1, 5) and suite.failed == 0:
        suite.fail(f"pytest exit status {proc.returncode}")


def make_variable(name: str) -> str:
    """A list the build declares (C_TESTS, C_SOURCE_DIRS, ...): `make print-NAME`."""
    proc = subprocess.run(
        ["make", "-s", "--no-print-directory", f"print-{name}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise SystemExit(f"run_tests: make print-{name} failed: {proc.stderr.strip()}")
    return proc.stdout.strip()


def c_sources(dirs: list[str]) -> list[str]:
    files: list[str] = []
    for top in dirs:
        for path in sorted((ROOT / top).rglob("*.[ch]")):
            files.append(str(path.relative_to(ROOT)))
    return files


TIER_SUITES = {
    "unit": ("c", "c-asan", "format", "ruff", "pytest"),
    "sil": ("c-ppc", "c-m4f", "fuzz", "pytest"),
    "hil": ("pytest",),
    "all": ("c", "c-asan", "c-ppc", "c-m4f", "fuzz", "format", "ruff", "pytest"),
}
TIER_MARKERS = {"unit": "not sil and not hil", "sil": "sil", "hil": "hil", "all": ""}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default="build", help="normal build folder")
    parser.add_argument("--asan-build", default="build/asan", help="sanitizer build folder")
    parser.add_argument(
        "--c-tests", default=None, help="space-separated Unity executables (default: make's)"
    )
    parser.add_argument(
        "--c-dirs", default=None, help="C source folders to format-check (default: make's)"
    )
    parser.add_argument(
        "--py-dirs", default=None, help="Python source folders for ruff (default: make's)"
    )
    parser.add_argument(
        "--tier", default="all", choices=sorted(TIER_SUITES), help="which tests (default all)"
    )
    parser.add_argument(
        "--ppc-tests",
        action="append",
        default=[],
        help="space-separated PowerPC executables (may be given several times)",
    )
    parser.add_argument(
        "--m4f-tests",
        action="append",
        default=[],
        help="space-separated Cortex-M4F ELF files for qemu-system-arm (may be repeated)",
    )
    parser.add_argument(
        "--fuzz-targets", default="", help="space-separated fuzz target names (tests/fuzz/)"
    )
    parser.add_argument(
        "--fuzz-seconds", type=int, default=10, help="fuzzing budget per target [s] (default 10)"
    )
    parser.add_argument("--only", default="", help="comma-separated suites to run (default all)")
    parser.add_argument("pytest_args", nargs="*", help="extra arguments for pytest")
    args = parser.parse_args()
    only = set(filter(None, args.only.split(",")))

    def wanted(name: str) -> bool:
        return name in TIER_SUITES[args.tier] and (not only or name in only)

    build = Path(args.build)
    c_tests = [Path(t) for t in (args.c_tests or make_variable("C_TESTS")).split()]
    c_dirs = (args.c_dirs or make_variable("C_SOURCE_DIRS")).split()
    py_dirs = (args.py_dirs or make_variable("PY_SOURCE_DIRS")).split()
    results: list[SuiteResult] = []

    def suite(name: str) -> SuiteResult:
        result = SuiteResult(name)
        results.append(result)
        print(f"== {name}", flush=True)
        return result

    if wanted("c"):
        s = suite("c")
        t0 = time.monotonic()
        for test in c_tests:
            run_unity(test, s, [str(test)])
        s.seconds = time.monotonic() - t0
    if wanted("c-asan"):
        s = suite("c-asan")
        t0 = time.monotonic()
        for test in c_tests:
            asan_test = Path(args.asan_build) / test.relative_to(build)
            run_unity(asan_test, s, [str(asan_test)])
        s.seconds = time.monotonic() - t0
    ppc_tests = " ".join(args.ppc_tests).split()
    if wanted("c-ppc") and ppc_tests:
        s = suite("c-ppc")
        t0 = time.monotonic()
        qemu = shutil.which("qemu-ppc") or shutil.which("qemu-ppc-static") or "qemu-ppc"
        for test in ppc_tests:
            run_unity(Path(test), s, [qemu, "-cpu", PPC_CPU, test])
        s.seconds = time.monotonic() - t0
    m4f_tests = " ".join(args.m4f_tests).split()
    if wanted("c-m4f") and m4f_tests:
        s = suite("c-m4f")
        t0 = time.monotonic()
        for test in m4f_tests:
            run_unity(Path(test), s, qemu_m4f.command(test))
        s.seconds = time.monotonic() - t0
    fuzz_targets = args.fuzz_targets.split()
    if wanted("fuzz") and fuzz_targets:
        s = suite("fuzz")
        t0 = time.monotonic()
        for target in fuzz_targets:
            cmd = [sys.executable, "tests/fuzz/run_fuzz.py", "--build", str(build),
                   "--seconds", str(args.fuzz_seconds), target]  # fmt: skip
            proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
            print(proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else target)
            if proc.returncode == 0:
                s.passed += 1
            else:
                s.fail(f"fuzz_{target}")
                sys.stdout.write((proc.stdout + proc.stderr)[-6000:])
        s.seconds = time.monotonic() - t0
    if wanted("format"):
        s = suite("format")
        t0 = time.monotonic()
        run_check("clang-format", ["clang-format", "--dry-run", "-Werror", *c_sources(c_dirs)], s)
        s.seconds = time.monotonic() - t0
    if wanted("ruff"):
        s = suite("ruff")
        t0 = time.monotonic()
        run_check("ruff check", [sys.executable, "-m", "ruff", "check", *py_dirs], s)
        s.seconds = time.monotonic() - t0
    if wanted("pytest"):
        s = suite("pytest")
        t0 = time.monotonic()
        marker = TIER_MARKERS[args.tier]
        selection = ["-m", marker] if marker else []
        run_pytest([*selection, *(args.pytest_args or ["tests"])], build / "pytest-junit.xml", s)
        s.seconds = time.monotonic() - t0

    print()
    for r in results:
        print(f"{r.name:8s} {r.passed:5d} passed {r.failed:4d} failed  {r.seconds:7.1f} s")
        for what in r.failures:
            print(f"         FAILED {what}")
    passed = sum(r.passed for r in results)
    failed = sum(r.failed for r in results)
    if passed == 0 and failed == 0:
        print("no test ran")
        failed = 1
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
