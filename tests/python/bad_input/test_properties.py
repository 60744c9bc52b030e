"""Property tests (hypothesis) of the host tools (issue 16): scenario files round-trip,
analysis of any finite log never raises and never emits a non-finite result, and the codec's
pack/unpack is the identity within resolution over every signal's full DBC range."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rig_host import analysis, logio, protocol, scenario

SETTINGS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)

# ---------------------------------------------------------------- scenario round trip

finite = st.floats(allow_nan=False, allow_infinity=False)
SP = scenario.SETPOINT_RANGE_DEGC


def _in(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


label = st.text(st.characters(codec="utf-8", exclude_categories=("Cs", "Cc")), max_size=20)
steps = st.one_of(
    st.fixed_dictionaries(
        {"kind": st.just("setpoint"), "a_degc": _in(*SP), "b_degc": _in(*SP)},
        optional={"a_enable": st.booleans(), "b_enable": st.booleans(), "label": label},
    ),
    st.fixed_dictionaries({"kind": st.just("dwell"), "duration_s": _in(0, 1e4)}),
    st.fixed_dictionaries(
        {"kind": st.just("ramp"), "to_hz": _in(0, scenario.SPEED_MAX_HZ)},
        optional={"label": label},
    ).flatmap(
        lambda d: st.one_of(
            st.just({**d, "rate_hz_s": 0.8}),
            _in(1e-3, scenario.RAMP_MAX_HZ_S).map(lambda r: {**d, "rate_hz_s": r}),
            _in(scenario.SPEED_MAX_HZ / scenario.RAMP_MAX_HZ_S, 1e4).map(
                lambda s: {**d, "duration_s": s}
            ),
        )
    ),
    st.fixed_dictionaries(
        {
            "kind": st.just("sweep"),
            "from_hz": _in(0, scenario.SPEED_MAX_HZ),
            "to_hz": _in(0, scenario.SPEED_MAX_HZ),
            "step_hz": _in(0.5, scenario.SPEED_MAX_HZ),
            "dwell_s": _in(0.1, 100),
            "directions": st.lists(st.sampled_from(["up", "down"]), min_size=1, max_size=4),
        }
    ),
    st.fixed_dictionaries(
        {"kind": st.just("release"), "alpha_deg": _in(-5, 5), "duration_s": _in(0.1, 100)}
    ),
    st.fixed_dictionaries({"kind": st.sampled_from(["stop", "hold", "clear_faults"])}),
)
rig_tables = st.fixed_dictionaries(
    {}, optional={"config": st.sampled_from(["steel", "sma"]), "temp_c": _in(-20, 120)}
)


@SETTINGS
@given(name=label, rig=rig_tables, steps=st.lists(steps, min_size=1, max_size=12))
def test_scenario_files_round_trip(name: str, rig: dict, steps: list[dict]) -> None:
    text = scenario.dumps(name, rig, steps)
    doc = tomllib.loads(text)
    assert doc.get("name") == name and doc.get("rig", {}) == rig and doc["step"] == steps
    assert scenario.dumps(doc["name"], doc.get("rig", {}), doc["step"]) == text
    sc = scenario.loads(Path("p.toml"), text)
    again = scenario.loads(Path("p.toml"), scenario.dumps(sc.name, sc.rig, doc["step"]))
    assert [(c.t_s, c.command, c.args) for c in sc.commands] == [
        (c.t_s, c.command, c.args) for c in again.commands
    ]
    for c in sc.commands:  # what the firmware would refuse never leaves the host
        if c.command in ("run", "set_speed"):
            assert 0 < c.args["ramp_rate_hz_s"] <= scenario.RAMP_MAX_HZ_S
            assert 0 <= c.args["target_speed_hz"] <= scenario.SPEED_MAX_HZ
        assert math.isfinite(c.t_s)


# ---------------------------------------------------------------- analysis of finite logs

COLUMNS = ("speed_hz", "alpha_rad", "beta_rad", "chamber_a_degc", "setpoint_a_degc")


@st.composite
def finite_runs(draw: st.DrawFn) -> str:
    n = draw(st.integers(2, 300))
    dt = draw(_in(1e-4, 0.1))
    t0 = draw(_in(0, 1e4))
    cols = {"t_s": [t0 + i * dt for i in range(n)]}
    for c in COLUMNS:
        kind = draw(st.sampled_from(["const", "ramp", "sine", "random"]))
        a, b = draw(_in(-1e3, 1e3)), draw(_in(-1e3, 1e3))
        if kind == "const":
            v = [a] * n
        elif kind == "ramp":
            v = list(np.linspace(a, b, n))
        elif kind == "sine":
            v = list(a * np.sin(np.arange(n) * draw(_in(0.01, 3.0))))
        else:
            v = draw(st.lists(_in(-1e3, 1e3), min_size=n, max_size=n))
        cols[c] = v
    lines = [",".join(cols)] + [",".join(repr(float(cols[c][i])) for c in cols) for i in range(n)]
    return "\n".join(lines) + "\n"


@SETTINGS
@given(text=finite_runs(), kind=st.sampled_from([None, "ramp", "sweep", "release", "constant"]))
def test_analysis_of_any_finite_log_is_finite(tmp_path_factory, text: str, kind: str | None):
    p = tmp_path_factory.mktemp("run") / "run.csv"
    p.write_text(text)
    run = logio.read_csv(p)
    assert run.issues == []
    res = analysis.analyze(run, label="prop", kind=kind)
    doc = res.to_json()
    json.dumps(doc, allow_nan=False)  # valid JSON
    bad: list[str] = []
    analysis.json_safe(res.to_json(), "", bad)  # every result of a finite log is finite
    assert bad == [], bad
    assert not [i for i in res.issues if i.startswith("results not finite")], res.issues


# ---------------------------------------------------------------- codec at full scale

DB = protocol.load_dbc()
MESSAGES = [m for m in DB.messages]


@st.composite
def message_values(draw: st.DrawFn) -> tuple[str, dict[str, float]]:
    msg = draw(st.sampled_from(MESSAGES))
    values: dict[str, float] = {}
    for s in msg.signals:
        if s.name in ("Crc", "AliveCounter"):
            continue
        lo, hi = float(s.minimum), float(s.maximum)
        edge = draw(st.sampled_from(["min", "max", "any"]))
        v = lo if edge == "min" else hi if edge == "max" else draw(_in(lo, hi))
        values[s.name] = v
    return msg.name, values


@settings(max_examples=400, deadline=None, derandomize=True)
@given(mv=message_values(), alive=st.integers(0, 15))
def test_codec_is_identity_within_resolution(mv: tuple[str, dict[str, float]], alive: int):
    name, values = mv
    msg = DB.get_message_by_name(name)
    fid, data = protocol.encode(DB, name, values, alive)
    assert fid == msg.frame_id and len(data) == 8
    assert protocol.crc_ok(fid, data) and protocol.alive_of(data) == alive
    back = msg.decode(data, decode_choices=False, scaling=True)
    for s in msg.signals:
        if s.name in values:
            assert abs(float(back[s.name]) - values[s.name]) <= s.scale / 2 + 1e-9 * abs(
                values[s.name]
            ), (name, s.name, values[s.name], back[s.name])


def test_codec_full_scale_of_every_signal() -> None:
    """Every signal of every frame at its DBC minimum and maximum (all at once), exactly."""
    for msg in MESSAGES:
        for edge in ("minimum", "maximum"):
            values = {
                s.name: float(getattr(s, edge))
                for s in msg.signals
                if s.name not in ("Crc", "AliveCounter")
            }
            _, data = protocol.encode(DB, msg.name, values, 7)
            back = msg.decode(data, decode_choices=False, scaling=True)
            for k, v in values.items():
                sig = msg.get_signal_by_name(k)
                assert abs(float(back[k]) - v) <= sig.scale / 2 + 1e-9 * abs(v), (msg.name, k)


def test_shipped_scenarios_round_trip() -> None:
    root = Path(__file__).resolve().parents[3] / "scenarios"
    files = sorted(root.glob("*.toml"))
    assert files
    for f in files:
        sc = scenario.load(f)
        doc = tomllib.loads(f.read_text())
        again = scenario.loads(f, scenario.dumps(sc.name, sc.rig, doc["step"]))
        assert [(c.t_s, c.command, c.args) for c in again.commands] == [
            (c.t_s, c.command, c.args) for c in sc.commands
        ], f
