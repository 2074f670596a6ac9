"""Measured files for ``kneecosim diagnose`` (``orchestrator.measured``): CSV and OpenSim
storage read in SI, and anything else refused with the file and the reason."""
import h5py
import numpy as np
import pytest

from orchestrator.measured import read_measured
from units.errors import InputError


def test_csv_and_storage_files_read_in_si(tmp_path):
    csv = tmp_path / "m.csv"
    csv.write_text("time [s],knee.tf.anterior [mm],knee.tf.internal [deg]\n"
                   "0,1.0,10\n0.5,2.0,20\n1.0,3.0,30\n")
    sto = tmp_path / "m.sto"
    sto.write_text("trial\nversion=1\nnRows=3\ninDegrees=yes\nendheader\n"
                   "time\tknee.tf.anterior [mm]\tknee.tf.internal [deg]\n"
                   "0\t1.0\t10\n0.5\t2.0\t20\n1.0\t3.0\t30\n")
    for path in (csv, sto):
        m = read_measured(path)
        assert np.allclose(m.values["knee.tf.anterior"], [1e-3, 2e-3, 3e-3])
        assert np.allclose(m.values["knee.tf.internal"], np.radians([10, 20, 30]))
        assert m.units["knee.tf.anterior"] == "mm"


@pytest.mark.parametrize("text, message", [
    ("t,knee.tf.anterior [mm]\n0,1\n1,2\n", r"m.csv:1: the first column must be 'time'"),
    ("time,knee.tf.anterior\n0,1\n1,2\n", r"column 2 'knee.tf.anterior' must read"),
    ("time,knee.tf.anterior [furlong]\n0,1\n1,2\n", r"unknown unit 'furlong'"),
    ("time,knee.tf.anterior [mm]\n0,1\n0,2\n", r"time must increase strictly; sample 1"),
    ("time,knee.tf.anterior [mm]\n0,1\n1,x\n", r"m.csv:3: a value that is not a number"),
])
def test_bad_csv_is_refused_naming_file_and_reason(tmp_path, text, message):
    path = tmp_path / "m.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        read_measured(path)


def test_hdf5_channel_without_unit_and_other_formats_are_refused(tmp_path):
    path = tmp_path / "m.h5"
    with h5py.File(path, "w") as f:
        f["time"] = [0.0, 1.0]
        f["knee/tf.anterior"] = [0.0, 1.0]
    with pytest.raises(InputError, match=r"m.h5: /knee/tf.anterior has no 'unit' attribute"):
        read_measured(path)
    other = tmp_path / "m.xlsx"
    other.write_text("")
    with pytest.raises(InputError, match=r"m.xlsx: measured data must be HDF5"):
        read_measured(other)
