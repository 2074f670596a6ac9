"""Small table files the reader and Table tests both write to tmp_path, and two helpers."""
from __future__ import annotations

from pathlib import Path

import pytest

FLEXION_CSV = """\
# knee flexion during a squat
# source: made up for the test
time [s],flexion [deg],load
0.0,0.0,100
0.5,45.0,150
1.0,90.0,200
"""


STORAGE_V1 = (
    "Coordinates\n"
    "version=1\n"
    "nRows=3\n"
    "nColumns=3\n"
    "inDegrees=yes\n"
    "\n"
    "Units are S.I. units (second, meters, Newtons, ...)\n"
    "endheader\n"
    "time\tknee_angle_r\tpelvis_tx\n"
    "      0.00000000\t    -5.00000000\t      0.50000000\n"
    "      0.50000000\t   -45.00000000\t      0.75000000\n"
    "      1.00000000\t    -5.00000000\t      1.00000000\n"
)


TRC = (
    "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\n"
    "100.00\t100.00\t3\t2\tmm\t100.00\n"
    "Frame#\tTime\tR.Knee\t\t\tL.Knee\t\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\n"
    "\n"
    "1\t0.00\t1.0\t2.0\t3.0\t4.0\t5.0\t6.0\t\n"
    "2\t0.01\t1.5\t2.5\t3.5\t\t\t\t\n"
    "3\t0.02\t2.0\t3.0\t4.0\t5.0\t6.0\t7.0\t\n"
)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def message(excinfo: pytest.ExceptionInfo) -> str:
    return str(excinfo.value)
