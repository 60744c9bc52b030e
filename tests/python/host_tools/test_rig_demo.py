"""`rig demo --params`: the demo's runs take plant configuration files (the rig's twin) on top
of the builtin sets, each file for the runs its `base =` line names; the runners get it as
`--params FILE` (sim, sil), `--params FILE` of the HIL session (the plant node), {params} (cmd)."""

from __future__ import annotations

from pathlib import Path

import pytest
from rig_host import runmeta
from rig_host.cli import main as rig_main
from rig_host.demo import DEMO_RUNS, _template_argv, hil_spec, params_by_config, sil_argv
from rig_host.errors import RigError

ROOT = Path(__file__).resolve().parents[3]
SIM = ROOT / "build" / "hil_plant_sim"
TWIN = {c: ROOT / "hil_plant" / "configs" / f"{c}_rig.cfg" for c in ("sma", "steel")}


def _mode_rows(rows: object) -> dict[tuple[str, int], tuple[float, float]]:
    assert isinstance(rows, list)
    return {(r["config"], r["mode"]): (r["measured_deg"], r["measured_hz"]) for r in rows
            if r["measured_deg"] is not None}  # fmt: skip


def test_demo_sim_runs_the_twin_when_given_its_params(tmp_path: Path) -> None:
    if not SIM.exists():
        pytest.fail(f"{SIM} not built")
    from rig_host.demo import run_demo

    paper = run_demo("sim", tmp_path / "paper")
    twin = run_demo("sim", tmp_path / "twin", params=[TWIN["sma"], TWIN["steel"]])
    for r in DEMO_RUNS:
        meta = runmeta.read(tmp_path / "twin" / f"{r.key}.csv")
        assert meta is not None
        i = meta.command.index("--params")
        assert meta.command[i + 1] == str(TWIN[r.config].resolve()), r.key
        plain = runmeta.read(tmp_path / "paper" / f"{r.key}.csv")
        assert plain is not None and "--params" not in plain.command
    a, b = _mode_rows(paper["rows"]), _mode_rows(twin["rows"])
    assert a and set(a) == set(b)
    # the twin's stiffer magnets and springs move every configuration's first critical speed up
    for key in ("sma30", "sma70", "steel"):
        assert b[(key, 1)][1] > a[(key, 1)][1] + 0.05, (key, a[(key, 1)], b[(key, 1)])
    assert "plant: sma sma_rig.cfg, steel steel_rig.cfg" in Path(str(twin["html"])).read_text()


def test_params_reach_sil_hil_and_command_runners(tmp_path: Path) -> None:
    plant = params_by_config([TWIN["sma"]])
    sma30, steel = DEMO_RUNS[0], DEMO_RUNS[2]
    argv = sil_argv(sma30, ROOT, tmp_path / "x", plant)
    assert argv[argv.index("--params") + 1] == str(TWIN["sma"].resolve())
    assert "--params" not in sil_argv(steel, ROOT, tmp_path / "x", plant)  # builtin steel
    assert hil_spec(sma30, tmp_path, plant).params == str(TWIN["sma"].resolve())
    assert hil_spec(steel, tmp_path, plant).params is None
    cmd = _template_argv(sma30, "run --p={params} {config}", ROOT, tmp_path / "x", plant)
    assert cmd == ["run", f"--p={TWIN['sma'].resolve()}", "sma"]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("k1_N_m = 1600\n", "needs one 'base = sma'"),
        ("base = brass\n", "needs one 'base = sma'"),
        ("base = sma\nbase = steel\n", "needs one 'base = sma'"),
    ],
)
def test_params_files_must_name_their_configuration(
    tmp_path: Path, text: str, message: str
) -> None:
    p = tmp_path / "p.cfg"
    p.write_text(text)
    with pytest.raises(RigError, match=message):
        params_by_config([p])


def test_two_files_for_one_configuration_and_csv_source_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    with pytest.raises(RigError, match="two files for sma"):
        params_by_config([TWIN["sma"], TWIN["sma"]])
    rc = rig_main(["demo", "--source", "csv", "--csv-dir", str(tmp_path),
                   "--params", str(TWIN["sma"]), "--out", str(tmp_path / "o")])  # fmt: skip
    assert rc == 2
    assert "--source csv" in capsys.readouterr().err
