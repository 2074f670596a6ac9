"""Tests of orchestrator.tables.Table: declarations, units, interpolation, extrapolation and
their errors (the readers: ``test_table_files``)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from table_samples import FLEXION_CSV, STORAGE_V1, TRC, message, write

from orchestrator.table_files import RawTable, TableError, read_csv, read_sto, read_trc
from orchestrator.tables import EXTRAPOLATIONS, INTERPOLATIONS, Table

# ----------------------------------------------------------------------------------- Table


def step_table(interpolation: str = "linear", extrapolation: str = "hold") -> Table:
    raw = RawTable([0.0, 1.0, 2.0, 4.0], {"y": [0.0, 10.0, 0.0, 20.0], "z": [1, 2, 3, 4]},
                   source="/somewhere/steps.csv")
    return Table(raw, interpolation=interpolation, extrapolation=extrapolation, name="steps")


@pytest.mark.parametrize("t, expected", [
    (0.0, 0.0), (0.25, 2.5), (1.0, 10.0), (1.5, 5.0), (3.0, 10.0), (3.5, 15.0), (4.0, 20.0)])
def test_linear(t, expected):
    assert step_table("linear").sample("y", t) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("t, expected", [
    (0.0, 0.0), (0.99, 0.0), (1.0, 10.0), (1.99, 10.0), (2.0, 0.0), (3.99, 0.0), (4.0, 20.0)])
def test_previous(t, expected):
    assert step_table("previous").sample("y", t) == expected


@pytest.mark.parametrize("t, expected", [
    (0.49, 0.0), (0.5, 10.0), (1.4, 10.0), (2.9, 0.0), (3.0, 20.0), (3.1, 20.0), (4.0, 20.0)])
def test_nearest_ties_go_to_the_later_sample(t, expected):
    assert step_table("nearest").sample("y", t) == expected


def test_cubic_is_not_a_knot_and_reproduces_a_cubic():
    times = np.array([0.0, 0.5, 1.5, 2.0, 3.0])
    raw = RawTable(times, {"y": times ** 3 - 2 * times ** 2 + 1})
    table = Table(raw, interpolation="cubic")
    for t in (0.2, 1.1, 2.7):
        assert table.sample("y", t) == pytest.approx(t ** 3 - 2 * t ** 2 + 1, abs=1e-12)
    assert table.sample("y", 1.1) == pytest.approx(-0.089, abs=1e-12)
    assert table.sample_many(["y"], 1.1)[0] == pytest.approx(-0.089, abs=1e-12)


def test_cubic_through_two_points_is_a_line():
    table = Table(RawTable([0.0, 2.0], {"y": [1.0, 5.0]}), interpolation="cubic")
    assert table.sample("y", 0.5) == pytest.approx(2.0)


@pytest.mark.parametrize("interpolation", INTERPOLATIONS)
def test_every_mode_is_exact_at_samples(interpolation):
    table = step_table(interpolation)
    for t, y in zip([0.0, 1.0, 2.0, 4.0], [0.0, 10.0, 0.0, 20.0]):
        assert table.sample("y", t) == y
        assert table.sample_many(["y"], t)[0] == y


@pytest.mark.parametrize("interpolation", INTERPOLATIONS)
def test_sample_many_matches_sample(interpolation):
    table = step_table(interpolation)
    for t in np.linspace(-1.0, 5.0, 61):
        many = table.sample_many(["z", "y"], t)
        assert many == pytest.approx([table.sample("z", t), table.sample("y", t)], abs=1e-12)


def test_sample_many_returns_a_new_array():
    table = step_table("previous")
    first = table.sample_many(["y", "z"], 1.0)
    first[:] = -1.0
    np.testing.assert_array_equal(table.sample_many(["y", "z"], 1.0), [10.0, 2.0])
    with pytest.raises(TypeError, match="sequence of column names"):
        table.sample_many("y", 1.0)


@pytest.mark.parametrize("interpolation", INTERPOLATIONS)
def test_hold_clamps_to_end_values(interpolation):
    table = step_table(interpolation, "hold")
    assert table.sample("y", -3.0) == 0.0
    assert table.sample("y", 100.0) == 20.0
    np.testing.assert_array_equal(table.sample_many(["y", "z"], 9.0), [20.0, 4.0])


def test_error_extrapolation_names_table_and_time():
    table = step_table("linear", "error")
    with pytest.raises(TableError) as excinfo:
        table.sample("y", 4.5)
    assert message(excinfo) == ("table 'steps' (steps.csv): time 4.5 s is outside the table, "
                                "which covers [0.0, 4.0] s (extrapolation='error')")
    with pytest.raises(TableError, match=r"time -0.1 s is outside"):
        table.sample_many(["y"], -0.1)


def test_error_extrapolation_tolerates_rounding_at_the_ends():
    table = step_table("linear", "error")
    stop = 0.0
    for _ in range(40):  # macro steps of 0.1 s, summed as a master does
        stop += 0.1
    assert stop > 4.0
    assert table.sample("y", stop) == 20.0


def test_nan_time_is_refused():
    with pytest.raises(TableError, match="cannot sample at time nan"):
        step_table().sample("y", math.nan)


def test_missing_column_lists_what_the_table_has(tmp_path):
    raw = read_csv(write(tmp_path, "file.csv", "time,a,b,c\n0,1,2,3\n1,1,2,3\n"))
    table = Table(raw, name="name")
    with pytest.raises(TableError) as excinfo:
        table.sample("x", 0.0)
    assert message(excinfo) == "table 'name' (file.csv) has no column 'x'; it has: a, b, c"
    with pytest.raises(TableError, match="has no column 'x'"):
        table.sample_many(["a", "x"], 0.0)
    with pytest.raises(TableError, match="has no column 'x'"):
        table.unit("x")


def test_missing_column_suggests_a_close_name():
    with pytest.raises(TableError, match=r"no column 'yy' \(did you mean 'y'\?\); it has: y, z"):
        step_table().sample("yy", 0.0)


def test_table_name_defaults_to_file_stem():
    raw = RawTable([0.0, 1.0], {"a": [0.0, 1.0]}, source="/data/squat_profile.csv")
    assert Table(raw).name == "squat_profile"


def test_units_declared_complete_and_default(tmp_path):
    table = Table(read_csv(write(tmp_path, "flex.csv", FLEXION_CSV)), units={"load": "N"})
    assert table.unit("flexion") == "deg"  # from the file
    assert table.unit("load") == "N"  # declared
    assert Table(read_csv(tmp_path / "flex.csv")).unit("load") == "1"  # neither
    assert table.column_names == ("flexion", "load")
    assert "flexion" in table and "time" not in table


def test_declared_unit_matching_the_file_under_another_spelling(tmp_path):
    raw = read_csv(write(tmp_path, "m.csv", "time,moment [N.m]\n0,1\n1,2\n"))
    assert Table(raw, units={"moment": "m.N"}).unit("moment") == "m.N"


def test_declared_unit_conflicting_with_the_file(tmp_path):
    raw = read_csv(write(tmp_path, "flex.csv", FLEXION_CSV))
    with pytest.raises(TableError) as excinfo:
        Table(raw, units={"flexion": "rad"}, name="flex")
    assert message(excinfo) == ("table 'flex' (flex.csv): column 'flexion' is in 'deg' "
                                "according to the file but declared 'rad'")


def test_unknown_units(tmp_path):
    raw = read_csv(write(tmp_path, "f.csv", "time,force [lbf],b\n0,1,2\n1,2,3\n"))
    with pytest.raises(TableError, match=r"table 'f' \(f.csv\): column 'force': unknown unit "
                                         r"'lbf'"):
        Table(raw)
    raw = RawTable([0.0, 1.0], {"b": [0.0, 1.0]}, source="f.csv")
    with pytest.raises(TableError, match="column 'b': unknown unit 'furlong'"):
        Table(raw, units={"b": "furlong"})


def test_units_declared_for_a_missing_column():
    with pytest.raises(TableError, match="has no column 'flexion'"):
        Table(RawTable([0.0, 1.0], {"a": [0.0, 1.0]}), units={"flexion": "deg"})


def test_angular_units_must_agree_with_in_degrees(tmp_path):
    raw = read_sto(write(tmp_path, "ik.mot", STORAGE_V1))
    table = Table(raw, units={"knee_angle_r": "deg", "pelvis_tx": "m"})
    assert table.unit("knee_angle_r") == "deg"
    with pytest.raises(TableError) as excinfo:
        Table(raw, units={"knee_angle_r": "rad"}, name="ik")
    assert message(excinfo) == ("table 'ik' (ik.mot): column 'knee_angle_r' is declared "
                                "'rad' but the file says inDegrees=yes")
    radians = read_sto(write(tmp_path, "rad.sto", STORAGE_V1.replace("inDegrees=yes",
                                                                     "inDegrees=no")))
    with pytest.raises(TableError, match="declared 'deg/s' but the file says inDegrees=no"):
        Table(radians, units={"knee_angle_r": "deg/s"})


def test_time_unit_ms_converts_to_seconds(tmp_path):
    raw = read_csv(write(tmp_path, "ms.csv", "time [ms],a\n0,0\n500,1\n1000,2\n"))
    table = Table(raw, time_unit="ms")
    np.testing.assert_array_equal(table.time, [0.0, 0.5, 1.0])
    assert (table.start, table.stop) == (0.0, 1.0)
    assert table.sample("a", 0.25) == pytest.approx(0.5)
    with pytest.raises(ValueError):
        table.time[0] = 1.0  # read-only


def test_time_unit_conflicting_with_the_file(tmp_path):
    raw = read_csv(write(tmp_path, "ms.csv", "time [ms],a\n0,0\n500,1\n"))
    with pytest.raises(TableError, match="the file gives time in 'ms' but the scenario "
                                         "declares time_unit='s'"):
        Table(raw)


@pytest.mark.parametrize("unit", ["percent", "min", "h"])
def test_unsupported_time_units(unit):
    with pytest.raises(TableError, match=f"time_unit '{unit}' is not supported; use one of: "
                                         f"s, ms"):
        Table(RawTable([0.0, 1.0], {"a": [0.0, 1.0]}), time_unit=unit)


def test_percent_time_explains_why():
    with pytest.raises(TableError, match="convert its time to seconds first"):
        Table(RawTable([0.0, 100.0], {"a": [0.0, 1.0]}), time_unit="percent")


def test_unknown_modes():
    raw = RawTable([0.0, 1.0], {"a": [0.0, 1.0]})
    with pytest.raises(TableError, match="interpolation 'spline' is not one of linear, "
                                         "previous, nearest, cubic"):
        Table(raw, interpolation="spline")
    with pytest.raises(TableError, match="extrapolation 'linear' is not one of hold, error"):
        Table(raw, extrapolation="linear")
    assert EXTRAPOLATIONS == ("hold", "error")


def test_cubic_refuses_gaps(tmp_path):
    raw = read_trc(write(tmp_path, "small.trc", TRC))
    assert Table(raw).sample("R.Knee.x", 0.005) == pytest.approx(1.25)
    with pytest.raises(TableError, match="these columns have gaps: L.Knee.x, L.Knee.y, "
                                         "L.Knee.z; use 'linear'"):
        Table(raw, interpolation="cubic")


def test_linear_is_exact_next_to_a_gap(tmp_path):
    table = Table(read_trc(write(tmp_path, "small.trc", TRC)))
    assert table.sample("L.Knee.x", 0.0) == 4.0
    assert math.isnan(table.sample("L.Knee.x", 0.005))


@pytest.mark.parametrize("interpolation", INTERPOLATIONS)
def test_single_sample_is_a_constant(interpolation):
    table = Table(RawTable([1.0], {"a": [7.0]}), interpolation=interpolation)
    assert table.sample("a", 0.0) == table.sample("a", 1.0) == table.sample("a", 5.0) == 7.0
    np.testing.assert_array_equal(table.sample_many(["a"], 3.0), [7.0])
