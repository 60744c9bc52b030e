"""`make` writes build/compile_commands.json (issue 2): one entry per compiled C source of the
normal build, so clangd / clang-tidy see the real flags."""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
DB = ROOT / "build" / "compile_commands.json"


def test_compile_commands_lists_every_component_with_its_flags() -> None:
    assert DB.exists(), f"{DB} missing: run make"
    entries = json.loads(DB.read_text())
    files = {e["file"] for e in entries}
    for src in (
        "hil_plant/src/plant.c",
        "firmware/core/ctrl.c",
        "posix_rt/can_linux.c",
        "firmware/boards/linux/rig_ctrl.c",
        "hil_plant/node/main.c",
    ):
        assert src in files, f"{src} not in {DB} ({len(entries)} entries)"
    assert any(f.startswith("tests/c/") for f in files), "no Unity test sources"
    for e in entries:
        assert (ROOT / e["file"]).exists() or Path(e["file"]).exists(), e["file"]
        assert "-Werror" in e["command"] and "-std=c11" in e["command"], e
        assert "/asan/" not in e["command"], "the sanitizer build has its own database"
    fw = next(e for e in entries if e["file"] == "firmware/core/ctrl.c")
    assert "-Wconversion" in fw["command"] and "-Wdouble-promotion" in fw["command"]
