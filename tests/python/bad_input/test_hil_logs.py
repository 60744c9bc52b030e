"""The HIL CAN log reader on a candump log cut mid-line (a killed candump leaves one): every
whole line is a frame, the partial last line is none, and nothing raises (issue 16)."""

from __future__ import annotations

from pathlib import Path

import pytest
from rig_host.hil.analysis import read_can

WHOLE = "(1.000000) vcan0 110#0011223344556677\n(1.001000) vcan0 111#00112233\n"


@pytest.mark.parametrize("tail", ["(1.002000) vcan0 110#00112", "(1.002000) vcan0 110#0011",
                                  "(1.0", "(1.002000) vc", ""])  # fmt: skip
def test_candump_log_cut_mid_line(tmp_path: Path, tail: str) -> None:
    p = tmp_path / "can.log"
    p.write_text(WHOLE + tail)
    can = read_can(p)
    assert list(can.can_id) == [0x110, 0x111] and list(can.dlc) == [8, 4]
