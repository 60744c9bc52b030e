"""Build step of the rig-host package: what a wheel carries besides src/.

A wheel (`pip install host_tools`, `pip wheel host_tools`) gets, generated here at build
time from the project's own sources and never committed:

- the LCM Python types as the top-level package `rig` (lcm-gen of the pinned lcm wheel,
  from lcm_types/*.lcm), imported as `import rig` without touching sys.path;
- the protocol's enumerations `rig_dbc_enums` (rig_host.dbcgen, from the DBC);
- the DBC and the .lcm sources as package data in rig_host/data/ (`rig bridge` and the
  analysis find them there: no --dbc needed).

The sources are the checkout's (../firmware/rig.dbc, ../lcm_types/) or, in an sdist, the
copies its build put into project_sources/. An editable install (the checkout's .venv) skips
all this: there `make` writes build/gen/python and the venv finds it (scripts/bootstrap.sh).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.command.sdist import sdist

HERE = Path(__file__).resolve().parent
SDIST_SOURCES = "project_sources"


def project_sources() -> tuple[Path, list[Path]]:
    """(the DBC, the .lcm files) of the checkout, else of the sdist's copy."""
    for base in (HERE.parent, HERE / SDIST_SOURCES):
        dbc = base / "firmware" / "rig.dbc"
        lcm = sorted((base / "lcm_types").glob("*.lcm"))
        if dbc.is_file() and lcm:
            return dbc, lcm
    raise SystemExit(
        f"rig-host build: firmware/rig.dbc and lcm_types/*.lcm not found next to {HERE} "
        f"or in {HERE / SDIST_SOURCES}: build from the project checkout or its sdist"
    )


def lcm_gen() -> str:
    for cand in (shutil.which("lcm-gen"), str(Path(sys.executable).parent / "lcm-gen")):
        if cand and Path(cand).exists():
            return cand
    raise SystemExit("rig-host build: lcm-gen not found (it comes with the lcm wheel)")


class BuildPyWithGenerated(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        out = Path(self.build_lib)
        dbc, lcm_files = project_sources()
        data = out / "rig_host" / "data"
        (data / "lcm").mkdir(parents=True, exist_ok=True)
        shutil.copy2(dbc, data / "rig.dbc")
        for f in lcm_files:
            shutil.copy2(f, data / "lcm" / f.name)
        with tempfile.TemporaryDirectory() as tmp:
            proc = subprocess.run(
                [lcm_gen(), "--python", "--ppath", tmp, *map(str, lcm_files)],
                capture_output=True,
                text=True,
            )
            if proc.returncode != 0:
                raise SystemExit(f"rig-host build: lcm-gen failed: {proc.stderr.strip()}")
            shutil.rmtree(out / "rig", ignore_errors=True)
            shutil.copytree(Path(tmp) / "rig", out / "rig")
        sys.path.insert(0, str(HERE / "src"))  # the build's own generator, not an install
        from rig_host import dbcgen

        try:
            dbcgen.generate(dbc, None, out / "rig_dbc_enums.py", lcm_files)
        except dbcgen.GenError as exc:
            raise SystemExit(f"rig-host build: {dbc}: {exc}") from None


class SdistWithSources(sdist):
    def make_release_tree(self, base_dir: str, files: list[str]) -> None:
        super().make_release_tree(base_dir, files)
        dbc, lcm_files = project_sources()
        dest = Path(base_dir) / SDIST_SOURCES
        (dest / "firmware").mkdir(parents=True, exist_ok=True)
        (dest / "lcm_types").mkdir(parents=True, exist_ok=True)
        shutil.copy2(dbc, dest / "firmware" / "rig.dbc")
        for f in lcm_files:
            shutil.copy2(f, dest / "lcm_types" / f.name)


setup(cmdclass={"build_py": BuildPyWithGenerated, "sdist": SdistWithSources})
