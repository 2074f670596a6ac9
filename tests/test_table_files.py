"""Tests of orchestrator.table_files: the CSV, HDF5, OpenSim Storage and TRC readers, the
dispatch on extension and RawTable (Table itself: ``test_tables``).

Small files are written to tmp_path. The OpenSim gait10dof18musc example files are read from
the shared data folder, ``<shared>/data/gait10dof18musc``, where ``<shared>`` is
$KNEECOSIM_SHARED or the ``shared`` folder next to the repository; those tests skip when the
files are absent. They are never copied into the repository.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import h5py
import numpy as np
import pytest
from table_samples import FLEXION_CSV, STORAGE_V1, TRC, message, write

from orchestrator.table_files import (
    RawTable,
    TableError,
    read_csv,
    read_hdf5,
    read_sto,
    read_table,
    read_trc,
)
from orchestrator.tables import Table


def _shared_data() -> Path:
    shared = os.environ.get("KNEECOSIM_SHARED")
    root = Path(shared) if shared else Path(__file__).resolve().parents[2] / "shared"
    return root / "data"


GAIT = _shared_data() / "gait10dof18musc"


def gait_file(name: str) -> Path:
    path = GAIT / name
    if not path.is_file():
        pytest.skip(f"shared OpenSim example {path} is absent (set KNEECOSIM_SHARED to the "
                    f"folder holding data/gait10dof18musc)")
    return path


# ----------------------------------------------------------------------------------- CSV

def test_csv_reads_names_units_comments(tmp_path):
    raw = read_csv(write(tmp_path, "flex.csv", FLEXION_CSV))
    assert list(raw.columns) == ["flexion", "load"]
    np.testing.assert_array_equal(raw.time, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(raw.columns["flexion"], [0.0, 45.0, 90.0])
    assert raw.units == {"flexion": "deg", "load": None}
    assert raw.header["time_unit"] == "s"
    assert raw.header["comments"] == "knee flexion during a squat\nsource: made up for the test"
    assert raw.source.endswith("flex.csv")
    assert raw.in_degrees is None


@pytest.mark.parametrize("separator", [";", "\t"])
def test_csv_sniffs_semicolon_and_tab(tmp_path, separator):
    text = FLEXION_CSV.replace(",", separator)
    raw = read_csv(write(tmp_path, "flex.csv", text))
    assert list(raw.columns) == ["flexion", "load"]
    np.testing.assert_array_equal(raw.columns["load"], [100, 150, 200])


def test_csv_explicit_delimiter(tmp_path):
    path = write(tmp_path, "flex.csv", "time|a\n0|1\n1|2\n")
    raw = read_csv(path, delimiter="|")
    np.testing.assert_array_equal(raw.columns["a"], [1, 2])


def test_csv_time_column_anywhere_any_case_and_trailing_delimiters(tmp_path):
    path = write(tmp_path, "t.csv", "force [N],Time,\n1,0.0,\n\n2,0.1,\n")
    raw = read_csv(path)
    np.testing.assert_array_equal(raw.time, [0.0, 0.1])
    assert raw.units == {"force": "N"}


def test_csv_byte_order_mark(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes("\ufefftime,a\n0,1\n1,2\n".encode("utf-8"))
    assert list(read_csv(path).columns) == ["a"]


def test_csv_non_numeric_cell_names_file_line_and_column(tmp_path):
    lines = ["# comment", "time,flexion,load", "0,0,1", "1,1,1", "2,2,1", "", "3,abc,1"]
    path = write(tmp_path, "file.csv", "\n".join(lines) + "\n")
    with pytest.raises(TableError) as excinfo:
        read_csv(path)
    assert message(excinfo) == "file.csv line 7, column 'flexion': cannot read 'abc' as a number"


def test_csv_time_must_increase(tmp_path):
    rows = [f"{t:.1f},{t}" for t in (0.0, 0.1, 0.2, 0.3, 0.4)] + ["0.3,0"]
    # lines 1-6 are comments so that the offending row lands on line 12
    path = write(tmp_path, "file.csv", "#\n" * 5 + "time,a\n" + "\n".join(rows) + "\n")
    with pytest.raises(TableError) as excinfo:
        read_csv(path)
    assert message(excinfo) == "file.csv: time must increase: line 12 has 0.3 after 0.4"


def test_csv_equal_times_are_not_increasing(tmp_path):
    with pytest.raises(TableError, match="line 3 has 0.0 after 0.0"):
        read_csv(write(tmp_path, "file.csv", "time,a\n0,1\n0,2\n"))


def test_csv_nan_time(tmp_path):
    with pytest.raises(TableError, match=r"file.csv line 3: time is nan"):
        read_csv(write(tmp_path, "file.csv", "time,a\n0,1\nnan,2\n"))


def test_csv_ragged_row(tmp_path):
    path = write(tmp_path, "file.csv", "time,a,b\n0,1,2\n1,2\n")
    with pytest.raises(TableError) as excinfo:
        read_csv(path)
    assert message(excinfo) == ("file.csv line 3: 2 values, expected 3 (one per column: "
                                "time, a, b)")


def test_csv_missing_time_column(tmp_path):
    path = write(tmp_path, "file.csv", "t,a,b\n0,1,2\n")
    with pytest.raises(TableError) as excinfo:
        read_csv(path)
    assert message(excinfo) == "file.csv line 1: no 'time' column; columns: t, a, b"
    assert list(read_csv(path, time_column="t").columns) == ["a", "b"]


@pytest.mark.parametrize("text, expected", [
    ("", "file.csv: no header row"),
    ("# only a comment\n", "file.csv: no header row"),
    ("time,a\n", "file.csv: no data rows after the column names (line 1)"),
    ("time\n0\n", "file.csv line 1: no columns besides 'time'"),
    ("time,a,a\n0,1,2\n", "file.csv line 1: column 'a' appears twice"),
    ("time,,b\n0,1,2\n", "file.csv line 1: column 2 has no name"),
])
def test_csv_structural_errors(tmp_path, text, expected):
    with pytest.raises(TableError) as excinfo:
        read_csv(write(tmp_path, "file.csv", text))
    assert message(excinfo).startswith(expected)


def test_csv_not_utf8(tmp_path):
    path = tmp_path / "file.csv"
    path.write_bytes(b"time,angle [\xb0]\n0,1\n")
    with pytest.raises(TableError, match="file.csv: not UTF-8 text"):
        read_csv(path)


# ----------------------------------------------------------------------------------- HDF5


def write_results(path: Path) -> Path:
    """The layout kneecosim writes results in: /time and /<instance>/<variable>."""
    with h5py.File(path, "w") as f:
        f.attrs["scenario"] = "squat"
        f.create_dataset("time", data=[0.0, 0.1, 0.2]).attrs["unit"] = "s"
        knee = f.create_group("knee")
        knee.create_dataset("tf.flexion", data=[0.0, 0.5, 1.0]).attrs["unit"] = "rad"
        knee.create_dataset("tf.force", data=[1.0, 2.0, 3.0]).attrs["unit"] = np.bytes_(b"N")
        f.create_dataset("muscle/active", data=np.array([True, False, True]))
        f.create_dataset("matrix", data=np.zeros((3, 2)))
        f.create_dataset("short", data=[1.0, 2.0])
        f.create_dataset("label", data=np.array([b"a", b"b", b"c"]))
    return path


def test_hdf5_reads_nested_results(tmp_path):
    raw = read_hdf5(write_results(tmp_path / "run.h5"))
    assert sorted(raw.columns) == ["knee/tf.flexion", "knee/tf.force", "muscle/active"]
    assert raw.units == {"knee/tf.flexion": "rad", "knee/tf.force": "N", "muscle/active": None}
    np.testing.assert_array_equal(raw.columns["muscle/active"], [1.0, 0.0, 1.0])
    assert raw.header["time_unit"] == "s"
    assert raw.header["scenario"] == "squat"
    assert raw.header["skipped"] == "label, matrix, short"


def test_hdf5_selects_columns_by_path(tmp_path):
    raw = read_hdf5(write_results(tmp_path / "run.h5"), columns=["knee/tf.force"])
    assert list(raw.columns) == ["knee/tf.force"]
    np.testing.assert_array_equal(raw.columns["knee/tf.force"], [1.0, 2.0, 3.0])


def test_hdf5_group_argument(tmp_path):
    path = tmp_path / "profiles.hdf5"
    with h5py.File(path, "w") as f:
        run = f.create_group("runs/run1")
        run.create_dataset("time", data=[0.0, 1.0])
        run.create_dataset("flexion", data=[0.0, 2.0]).attrs["unit"] = "deg"
        f.create_dataset("time", data=[5.0, 6.0, 7.0])
    raw = read_table(path, group="runs/run1")
    assert raw.units == {"flexion": "deg"}
    np.testing.assert_array_equal(raw.time, [0.0, 1.0])


def test_hdf5_errors(tmp_path):
    path = write_results(tmp_path / "run.h5")
    with pytest.raises(TableError, match="run.h5 has no group '/nope'"):
        read_hdf5(path, group="/nope")
    with pytest.raises(TableError, match="run.h5: group '/knee' has no non-empty 1-D 'time'"):
        read_hdf5(path, group="/knee")
    with pytest.raises(TableError) as excinfo:
        read_hdf5(path, columns=["knee/tf.flex"])
    assert "run.h5: group '/' has no dataset 'knee/tf.flex'; it has: " in message(excinfo)
    assert "knee/tf.flexion" in message(excinfo)
    with pytest.raises(TableError, match="run.h5: dataset 'short' has shape \\(2,\\)"):
        read_hdf5(path, columns=["short"])


def test_hdf5_time_must_increase(tmp_path):
    path = tmp_path / "bad.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("time", data=[0.0, 0.4, 0.3])
        f.create_dataset("a", data=[1.0, 2.0, 3.0])
    with pytest.raises(TableError) as excinfo:
        read_hdf5(path)
    assert message(excinfo) == "bad.h5 /time: time must increase: index 2 has 0.3 after 0.4"


def test_hdf5_not_an_hdf5_file(tmp_path):
    with pytest.raises(TableError, match="fake.h5: cannot open as HDF5"):
        read_hdf5(write(tmp_path, "fake.h5", "time,a\n"))


def test_table_on_hdf5_results(tmp_path):
    table = Table(read_table(write_results(tmp_path / "run.h5")))
    assert table.unit("knee/tf.flexion") == "rad"
    assert table.sample("knee/tf.flexion", 0.15) == pytest.approx(0.75)


# ----------------------------------------------------------------------------------- Storage



def test_sto_version_1(tmp_path):
    raw = read_sto(write(tmp_path, "ik.mot", STORAGE_V1))
    assert list(raw.columns) == ["knee_angle_r", "pelvis_tx"]
    assert raw.units == {"knee_angle_r": None, "pelvis_tx": None}
    assert raw.in_degrees is True
    assert raw.header["name"] == "Coordinates"
    assert raw.header["version"] == "1"
    assert raw.header["notes"] == "Units are S.I. units (second, meters, Newtons, ...)"
    np.testing.assert_array_equal(raw.columns["knee_angle_r"], [-5.0, -45.0, -5.0])


def test_sto_version_2_without_counts(tmp_path):
    text = ("inDegrees=no\nDataType=double\nversion=2\nOpenSimVersion=4.0\nendheader\n"
            "time\tsoleus_r\n0\t10\n0.01\t12\n")
    raw = read_sto(write(tmp_path, "forces.sto", text))
    assert raw.in_degrees is False
    assert raw.header["OpenSimVersion"] == "4.0"
    np.testing.assert_array_equal(raw.columns["soleus_r"], [10.0, 12.0])


def test_sto_whitespace_separated_and_padded_header(tmp_path):
    text = "name\t\t\nnRows=2\t\t\nendheader\t\t\ntime  a  b\n0  1  2\n1  3  4\n"
    raw = read_sto(write(tmp_path, "old.mot", text))
    assert list(raw.columns) == ["a", "b"]
    assert raw.in_degrees is None
    np.testing.assert_array_equal(raw.columns["b"], [2.0, 4.0])


@pytest.mark.parametrize("text, expected", [
    ("name\ntime\ta\n0\t1\n", "x.sto: no 'endheader' line"),
    ("endheader\n", "x.sto: no column labels after 'endheader' (line 1)"),
    ("endheader\nframe\ta\n0\t1\n", "x.sto line 2: the first column is 'frame'"),
    ("nRows=3\nendheader\ntime\ta\n0\t1\n1\t2\n", "x.sto: header says nRows=3 but the file has 2"),
    ("nColumns=3\nendheader\ntime\ta\n0\t1\n", "x.sto: header says nColumns=3 but the file has 2"),
    ("DataType=Vec3\nendheader\ntime\ta\n0\t1,2,3\n", "x.sto: DataType=Vec3"),
    ("x\ninDegrees=maybe\nendheader\ntime\ta\n0\t1\n", "x.sto line 2: inDegrees=maybe"),
    ("endheader\ntime\ta\n0\t1\n1\tx\n", "x.sto line 4, column 'a': cannot read 'x'"),
    ("endheader\ntime\ta\n0\t1\n1\t2\t3\n", "x.sto line 4: 3 values, expected 2"),
])
def test_sto_errors(tmp_path, text, expected):
    with pytest.raises(TableError) as excinfo:
        read_sto(write(tmp_path, "x.sto", text))
    assert message(excinfo).startswith(expected)


def test_real_ik_mot():
    raw = read_table(gait_file("subject01_walk_IK.mot"))
    assert raw.time.size == 151
    assert len(raw.columns) == 10  # nColumns=11 counts time
    assert "knee_angle_r" in raw.columns and "lumbar_extension" in raw.columns
    assert raw.in_degrees is True
    assert raw.header["name"] == "Coordinates"
    assert raw.time[0] == 0.0 and raw.time[-1] == 2.5
    assert raw.columns["knee_angle_r"][0] == pytest.approx(-5.12860733)
    assert set(raw.units.values()) == {None}


def test_real_id_sto():
    raw = read_table(gait_file("subject01_walk_ID.sto"))
    assert raw.time.size == 151 and len(raw.columns) == 10
    assert raw.in_degrees is False
    assert raw.time[0] == pytest.approx(-5e-7)
    assert raw.columns["knee_angle_r_moment"][0] == pytest.approx(-43.84569114)


def test_real_grf_mot():
    raw = read_table(gait_file("subject01_walk_grf.mot"))  # header lines padded with tabs
    assert raw.time.size == 1501 and len(raw.columns) == 18
    assert raw.header["nColumns"] == "19"
    assert raw.time[-1] == 2.5
    assert raw.columns["ground_force_vy"][0] == pytest.approx(745.4661142)


def test_real_ik_as_table():
    raw = read_table(gait_file("subject01_walk_IK.mot"))
    table = Table(raw, units={"knee_angle_r": "deg", "pelvis_tx": "m"}, name="ik")
    knee = raw.columns["knee_angle_r"]
    midpoint = 0.5 * (raw.time[10] + raw.time[11])
    assert table.sample("knee_angle_r", midpoint) == pytest.approx(0.5 * (knee[10] + knee[11]))
    with pytest.raises(TableError, match="declared 'rad' but the file says inDegrees=yes"):
        Table(raw, units={"knee_angle_r": "rad"})


# ----------------------------------------------------------------------------------- TRC



def test_trc_small_file(tmp_path):
    raw = read_trc(write(tmp_path, "small.trc", TRC))
    assert list(raw.columns) == ["R.Knee.x", "R.Knee.y", "R.Knee.z",
                                 "L.Knee.x", "L.Knee.y", "L.Knee.z"]
    assert set(raw.units.values()) == {"mm"}
    assert raw.header["DataRate"] == "100.00"
    np.testing.assert_array_equal(raw.time, [0.0, 0.01, 0.02])
    np.testing.assert_array_equal(raw.columns["R.Knee.z"], [3.0, 3.5, 4.0])
    assert math.isnan(raw.columns["L.Knee.x"][1])  # an unseen marker
    assert raw.columns["L.Knee.x"][2] == 5.0


@pytest.mark.parametrize("edit, expected", [
    (("PathFileType", "Path"), "m.trc line 1: expected 'PathFileType'"),
    (("\t3\t2\tmm", "\t4\t2\tmm"), "m.trc: header says NumFrames=4 but the file has 3"),
    (("\t3\t2\tmm", "\t3\t3\tmm"), "m.trc: header says NumMarkers=3 but the file has 2"),
    (("\tUnits\t", "\tUnit\t"), "m.trc line 2: no 'Units' field"),
    (("\tZ2\t\n", "\t\n"), "m.trc line 5: 5 X/Y/Z labels for 2 markers; expected 6"),
    (("Frame#\tTime", "Frame\tTime"), "m.trc line 4: expected the labels 'Frame#' and 'Time'"),
    (("3\t0.02\t2.0", "3\t0.02\tx"), "m.trc line 9, column 'R.Knee.x': cannot read 'x'"),
])
def test_trc_errors(tmp_path, edit, expected):
    with pytest.raises(TableError) as excinfo:
        read_trc(write(tmp_path, "m.trc", TRC.replace(*edit)))
    assert message(excinfo).startswith(expected)


def test_real_trc():
    raw = read_table(gait_file("subject01_walk.trc"))
    assert raw.time.size == 151
    assert len(raw.columns) == 3 * 41
    assert {"R.ASIS.x", "R.ASIS.y", "R.ASIS.z", "Top.Head.z"} <= set(raw.columns)
    assert set(raw.units.values()) == {"mm"}
    assert raw.header["DataRate"] == "60.00"
    assert raw.time[0] == 0.0 and raw.time[-1] == 2.5
    assert raw.columns["R.ASIS.x"][0] == pytest.approx(617.24762)
    table = Table(raw)
    assert table.unit("R.ASIS.x") == "mm"


# ----------------------------------------------------------------------------------- dispatch


@pytest.mark.parametrize("name, text", [
    ("a.csv", "time,a\n0,1\n1,2\n"),
    ("a.txt", "time\ta\n0\t1\n1\t2\n"),
    ("a.sto", "endheader\ntime\ta\n0\t1\n1\t2\n"),
    ("a.mot", "endheader\ntime\ta\n0\t1\n1\t2\n"),
    ("a.trc", TRC),
])
def test_read_table_dispatches_on_extension(tmp_path, name, text):
    raw = read_table(write(tmp_path, name, text))
    assert raw.time.size in (2, 3)


def test_read_table_format_override_and_errors(tmp_path):
    path = write(tmp_path, "profile.dat", "time,a\n0,1\n1,2\n")
    assert list(read_table(path, format="csv").columns) == ["a"]
    with pytest.raises(TableError, match="profile.dat: cannot tell the table format from the "
                                         "extension '.dat'"):
        read_table(path)
    with pytest.raises(TableError, match="profile.dat: unknown table format 'xls'"):
        read_table(path, format="xls")


# ----------------------------------------------------------------------------------- RawTable


def test_raw_table_copies_and_freezes():
    time = [0.0, 1.0]
    values = np.array([1.0, 2.0])
    raw = RawTable(time, {"a": values}, {"a": "N"}, header={"k": 1})
    values[0] = 99.0
    assert raw.columns["a"][0] == 1.0
    with pytest.raises(ValueError):
        raw.time[0] = 5.0
    assert raw.header == {"k": "1"}
    assert RawTable(time, {"a": [1, 2]}).units == {"a": None}


@pytest.mark.parametrize("kwargs, expected", [
    (dict(time=[], columns={}), "time must be a non-empty 1-D array"),
    (dict(time=[0, 1], columns={"a": [1]}), "column 'a' has shape (1,) but time has (2,)"),
    (dict(time=[0, 1], columns={"a": [1, 2]}, units={"b": "N"}),
     "units given for missing columns: b"),
    (dict(time=[0, 2, 1], columns={"a": [1, 2, 3]}),
     "time must increase: index 2 has 1.0 after 2.0"),
])
def test_raw_table_validates(kwargs, expected):
    with pytest.raises(TableError) as excinfo:
        RawTable(**kwargs)
    assert expected in message(excinfo)
