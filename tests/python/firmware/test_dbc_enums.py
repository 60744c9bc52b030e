"""The DBC's value tables are the one source of the protocol's enumerations: the generated C
header and Python enums carry them, the fixed fault-bit allocation is in the DBC, and a DBC or
LCM file that disagrees with a table fails the generator (so the build)."""

from __future__ import annotations

from pathlib import Path

import cantools
import pytest
from rig_host import dbc_enums, dbcgen

ROOT = Path(__file__).resolve().parents[3]
DBC = ROOT / "firmware" / "rig.dbc"
HEADER = ROOT / "build" / "gen" / "firmware" / "rig_enums.h"

# The team's fixed allocation (bit -> name); the bits not listed are reserved.
FAULT_BITS = dict(enumerate([
    "ESTOP", "PLANT_HB_LOST", "SENSOR_STALE", "OVERSPEED", "OVERTEMP_A", "OVERTEMP_B",
    "TC_A", "TC_B", "VIBRATION", "CONTACT", "CAN_ERRORS", "INPUT_INVALID", "HOST_LOST",
    "CMD_RATE", "FOLLOWING", "SPEED_PLAUS", "OVERSPEED_EMF", "OVERCURRENT", "I2T",
    "HEATER_A", "HEATER_B", "HEATER_STUCK_A", "HEATER_STUCK_B", "CHAMBER_XCHECK", "OVERRUN",
    "PROBE_PLAUS", "ACCEL_PLAUS",
])) | {27: "LOAD_TORQUE", 28: "HOST_SESSION", 30: "HOUSING"}  # fmt: skip


def test_fault_word_is_32_bits_with_every_allocated_name() -> None:
    db = cantools.database.load_file(str(DBC))
    faults = db.get_message_by_name("CTRL_STATUS").get_signal_by_name("Faults")
    assert faults.length == 32 and not faults.is_signed
    table = dict(db.dbc.value_tables["CTRL_F_BIT"])
    assert table == FAULT_BITS
    assert [f.name for f in dbc_enums.CtrlFBit] == list(FAULT_BITS.values())
    assert dbc_enums.fault_names((1 << 0) | (1 << 12) | (1 << 31)) == [
        "ESTOP",
        "HOST_LOST",
        "BIT31",
    ]


def test_generated_header_matches_the_dbc() -> None:
    assert HEADER.exists(), "make builds build/gen/firmware/rig_enums.h"
    text = HEADER.read_text()
    for n, name in FAULT_BITS.items():
        assert f"#define CTRL_F_{name} (1u << {n})\n" in text
        assert f"    CTRL_F_BIT_{name} = {n},\n" in text
    assert f"#define CTRL_F_ALL 0x{sum(1 << n for n in FAULT_BITS):08X}u\n" in text
    for value, label in dbc_enums.CtrlState.__members__.items():
        assert f"    CTRL_STATE_{value} = {int(label)},\n" in text
    assert "    CTRL_REQ_CLEAR_FAULTS = 4,\n" in text
    assert "    TSCHED_OP_CLEAR = 3,\n" in text


def test_signal_value_names_must_be_a_value_table(tmp_path: Path) -> None:
    bad = tmp_path / "bad.dbc"
    text = DBC.read_text()
    old = 'VAL_ 768 State 0 "BOOT" 1 "IDLE" 2 "RUN"'
    assert old in text
    bad.write_text(text.replace(old, 'VAL_ 768 State 0 "BOOT" 1 "IDLE" 2 "RUNNING"'))
    with pytest.raises(dbcgen.GenError, match=r"CTRL_TELEM_SPEED\.State"):
        dbcgen.generate(bad, None, None, [])


def test_lcm_constants_must_match_the_tables(tmp_path: Path) -> None:
    lcm = tmp_path / "controller_status_t.lcm"
    src = (ROOT / "lcm_types" / "controller_status_t.lcm").read_text()
    lcm.write_text(src.replace("STATE_FAULT = 5", "STATE_FAULT = 6"))
    assert dbcgen.main([str(DBC), "--lcm", str(lcm)]) == 1
    assert dbcgen.main([str(DBC), "--lcm", *map(str, (ROOT / "lcm_types").glob("*.lcm"))]) == 0


def test_generated_python_round_trip(tmp_path: Path) -> None:
    out_h, out_py = tmp_path / "e.h", tmp_path / "e.py"
    dbcgen.generate(DBC, out_h, out_py, [])
    ns: dict[str, object] = {}
    exec(out_py.read_text(), ns)
    assert ns["CtrlReq"].SET_SPEED == 5  # type: ignore[attr-defined]
    assert ns["CtrlFBit"].OVERRUN == 1 << 24  # type: ignore[attr-defined]
