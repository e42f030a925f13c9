"""FRF files (hinf_casadi.io.frf_files): CSV, UFF58 (written with pyuff), HDF5, load_structure."""

from __future__ import annotations

import importlib.util
import math
import os

import control as ct
import numpy as np
import pytest

import hinf_casadi as hc
from hinf_casadi.io.frf_files import (
    load_structure,
    read_frf_csv,
    read_frf_h5,
    read_uff58,
    save_frf_h5,
    write_frf_csv,
    write_uff58,
)
from hinf_casadi.structures import sample_frd

F = np.geomspace(1.0, 1e4, 200)


@pytest.fixture(scope="module")
def frd():
    return sample_frd(hc.SDOFStructure.paper(), F, name="sdof")


def _h(d):
    return np.asarray(d.frdata)[0, 0]


def _write(path, text):
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return str(path)


def _csv(path, header, rows):
    return _write(path, header + "\n" + "\n".join(",".join(repr(float(x)) for x in r)
                                                   for r in rows) + "\n")


# ---------------------------------------------------------------------------------- CSV


@pytest.mark.parametrize("form", ["real_imag", "mag_phase"])
def test_csv_round_trip(form, frd, tmp_path):
    p = write_frf_csv(tmp_path / "a.csv", frd, form=form)
    back = read_frf_csv(p)
    assert back.name == "sdof"
    assert np.allclose(back.omega, frd.omega, rtol=1e-15)
    assert np.max(np.abs(_h(back) / _h(frd) - 1)) < 1e-12
    with pytest.raises(FileExistsError):
        write_frf_csv(tmp_path / "a.csv", frd)


@pytest.mark.parametrize(("unit", "power", "scale"), [
    ("(mm/s^2)/N", 0, 1e3), ("g/N", 0, 1 / 9.80665), ("m/s^2/kN", 0, 1e3),
    ("(m/s)/N", 1, 1.0), ("m/N", 2, 1.0), ("um/N", 2, 1e6),
])
def test_csv_units_are_converted(unit, power, scale, frd, tmp_path):
    """A stated mobility or receptance is converted to the accelerance (and checked)."""
    h = _h(frd) * scale / (2j * np.pi * F) ** power
    p = _csv(tmp_path / "u.csv", f"frequency [Hz],real [{unit}],imag [{unit}]",
             zip(F, h.real, h.imag, strict=True))
    assert np.max(np.abs(_h(read_frf_csv(p)) / _h(frd) - 1)) < 1e-12


def test_csv_db_rad_s_semicolon(frd, tmp_path):
    h = _h(frd)
    rows = zip(2 * np.pi * F, 20 * np.log10(np.abs(h)), np.angle(h), strict=True)
    text = "# name: shaker test\nfrequency [rad/s];magnitude [dB re (m/s^2)/N];phase [rad]\n" \
        + "\n".join(";".join(repr(float(x)) for x in r) for r in rows)
    back = read_frf_csv(_write(tmp_path / "d.csv", text))
    assert back.name == "shaker test"
    assert np.max(np.abs(_h(back) / h - 1)) < 1e-12


def test_csv_errors_name_file_line_column(frd, tmp_path):
    h = _h(frd)
    good = [(f, x.real, x.imag) for f, x in zip(F, h, strict=True)]
    hdr = "frequency [Hz],real [(m/s^2)/N],imag [(m/s^2)/N]"
    p = _write(tmp_path / "x.csv", hdr + "\n1.0,abc,0.0\n")
    with pytest.raises(hc.ParameterError, match=r"x\.csv, line 2, column 2: 'abc' is not a "):
        read_frf_csv(p)
    rows = list(good)
    rows[5] = (rows[5][0], math.nan, 0.0)
    with pytest.raises(hc.ParameterError, match=r"line 7, column 2: 'nan'"):
        read_frf_csv(_csv(tmp_path / "n.csv", hdr, rows))
    rows = list(good)
    rows[9] = (rows[8][0],) + rows[9][1:]
    with pytest.raises(hc.ParameterError, match=r"line 11, column 1: duplicate frequency .* "
                                                r"on line 10"):
        read_frf_csv(_csv(tmp_path / "dup.csv", hdr, rows))
    rows = list(good)
    rows[3], rows[4] = rows[4], rows[3]
    with pytest.raises(hc.ParameterError, match=r"line 6, column 1: non-increasing"):
        read_frf_csv(_csv(tmp_path / "inc.csv", hdr, rows))
    with pytest.raises(hc.ParameterError, match=r"line 1, column 2: FRF unit 'V' not "):
        read_frf_csv(_csv(tmp_path / "v.csv", "frequency [Hz],real [V],imag [V]", good))
    with pytest.raises(hc.ParameterError, match=r"line 1, column 1: frequency unit ''"):
        read_frf_csv(_csv(tmp_path / "f.csv", "frequency,real [m/N],imag [m/N]", good))
    with pytest.raises(hc.ParameterError, match=r"line 3: 2 columns"):
        read_frf_csv(_write(tmp_path / "c.csv", hdr + "\n1,2,3\n4,5\n"))
    with pytest.raises(hc.ParameterError, match="no header row"):
        read_frf_csv(_write(tmp_path / "e.csv", "# only a comment\n"))


def test_csv_stated_unit_contradicted_by_the_data(frd, tmp_path):
    """Header says (m/s^2)/N but the numbers are a receptance: the slopes tell."""
    h = _h(frd) / (2j * np.pi * F) ** 2
    p = _csv(tmp_path / "r.csv", "frequency [Hz],real [(m/s^2)/N],imag [(m/s^2)/N]",
             zip(F, h.real, h.imag, strict=True))
    with pytest.raises(hc.ParameterError, match=r"r\.csv \(stated: accelerance.*looks like a "
                                                r"receptance"):
        read_frf_csv(p)


# -------------------------------------------------------------------------------- UFF58

needs_pyuff = pytest.mark.skipif(importlib.util.find_spec("pyuff") is None,
                                 reason="the optional pyuff package writes the UFF58 test files")


def _uff(path, h, f, *, spacing=0, ord_type=6, rsp=(1, 3), ref=(1, 3), num_type=12,
         binary=0, mode="overwrite"):
    import pyuff

    ds = pyuff.prepare_58(binary=binary, func_type=4, rsp_node=rsp[0], rsp_dir=rsp[1],
                          ref_node=ref[0], ref_dir=ref[1], data=h, x=f,
                          abscissa_spacing=spacing, abscissa_spec_data_type=18,
                          ordinate_spec_data_type=num_type, orddenom_spec_data_type=13)
    if ord_type == 6:
        pyuff.UFF(str(path)).write_sets([ds], mode=mode)
    else:  # single precision: pyuff's writer with force_double=False
        ds["ord_data_type"] = ord_type
        with open(path, "a" if mode == "add" else "w", encoding="utf-8") as fh:
            pyuff.datasets.dataset_58._write58(fh, ds, force_double=False)
    return str(path)


@needs_pyuff
@pytest.mark.parametrize(("spacing", "ord_type", "rtol"), [(0, 6, 1e-10), (1, 6, 1e-10),
                                                            (0, 5, 2e-5), (1, 5, 2e-5)])
def test_uff58_written_by_pyuff(spacing, ord_type, rtol, tmp_path):
    f = np.linspace(1.0, 5000.0, 300) if spacing else F
    sys = hc.SDOFStructure.paper().state_space()
    h = np.asarray(ct.frd(sys, 2 * np.pi * f).frdata)[0, 0]
    back = read_uff58(_uff(tmp_path / "a.uff", h, f, spacing=spacing, ord_type=ord_type))
    assert back.frdata.shape == (1, 1, f.size)
    assert np.max(np.abs(_h(back) / h - 1)) < rtol
    assert np.allclose(back.omega / (2 * np.pi), f, rtol=1e-5)  # E13.5 abscissae


@needs_pyuff
def test_uff58_own_writer_and_velocity_ordinate(frd, tmp_path):
    back = read_uff58(write_uff58(tmp_path / "w.uff", frd))
    assert np.max(np.abs(_h(back) / _h(frd) - 1)) < 1e-10
    mob = _h(frd) / (2j * np.pi * F)
    back = read_uff58(_uff(tmp_path / "v.uff", mob, F, num_type=11))
    # times j w with the file's E13.5 abscissae (5 significant digits)
    assert np.max(np.abs(_h(back) / _h(frd) - 1)) < 2e-5


@needs_pyuff
def test_uff58_binary_through_pyuff(frd, tmp_path):
    back = read_uff58(_uff(tmp_path / "b.uff", _h(frd), F, binary=1, mode="add"))
    assert np.max(np.abs(_h(back) / _h(frd) - 1)) < 1e-12


@needs_pyuff
def test_uff58_selection_and_driving_point(frd, tmp_path):
    p = _uff(tmp_path / "m.uff", _h(frd), F)
    _uff(p, _h(frd) * 0.5, F, rsp=(2, 3), mode="add")
    with pytest.raises(hc.ParameterError, match=r"2 FRF datasets \(58\); pass index="):
        read_uff58(p)
    assert np.allclose(_h(read_uff58(p, index=0)), _h(frd), rtol=1e-10)
    with pytest.raises(hc.ParameterError, match=r"line \d+, column 42: a transfer FRF"):
        read_uff58(p, index=1)
    assert np.allclose(_h(read_uff58(p, index=1, driving_point=False)), 0.5 * _h(frd),
                       rtol=1e-10)
    with pytest.raises(hc.ParameterError, match="index = 5"):
        read_uff58(p, index=5)


@needs_pyuff
def test_uff58_errors_name_line_and_column(frd, tmp_path):
    p = _uff(tmp_path / "e.uff", _h(frd), F)
    lines = open(p, encoding="utf-8").read().splitlines()
    data0 = 13  # 0-based: '-1', '58', records 1-11, then record 12
    bad = list(lines)
    bad[data0 + 4] = bad[data0 + 4][:13] + "nan".rjust(20) + bad[data0 + 4][33:]
    with pytest.raises(hc.ParameterError, match=rf"line {data0 + 5}, column 14: value 4 "):
        read_uff58(_write(tmp_path / "nan.uff", "\n".join(bad) + "\n"))
    bad = list(lines)
    bad[data0 + 2] = bad[data0 + 2][:13] + "1.x0e+00".rjust(20) + bad[data0 + 2][33:]
    with pytest.raises(hc.ParameterError, match=rf"line {data0 + 3}, column 14: record 12 value"):
        read_uff58(_write(tmp_path / "num.uff", "\n".join(bad) + "\n"))
    bad = list(lines)
    bad[data0 + 7] = lines[data0 + 6][:13] + bad[data0 + 7][13:]  # repeat a frequency
    with pytest.raises(hc.ParameterError, match=rf"line {data0 + 8}, column 1: abscissa value 7 "
                                                r".*duplicate"):
        read_uff58(_write(tmp_path / "dup.uff", "\n".join(bad) + "\n"))
    bad = list(lines)
    bad[7] = "    1" + bad[7][5:]  # record 6: function type 1 (time response)
    with pytest.raises(hc.ParameterError, match=r"line 8, column 1: function type 1"):
        read_uff58(_write(tmp_path / "ft.uff", "\n".join(bad) + "\n"))
    with pytest.raises(hc.ParameterError, match="no dataset 58"):
        read_uff58(_write(tmp_path / "none.uff", "hello\n"))
    disp = _h(frd) / (2j * np.pi * F) ** 2  # a receptance stored as acceleration
    with pytest.raises(hc.ParameterError, match="looks like a receptance"):
        read_uff58(_uff(tmp_path / "r.uff", disp, F))


# --------------------------------------------------------------------------- HDF5, dispatch


@needs_pyuff
def test_h5_round_trip_and_load_structure(frd, tmp_path):
    p = save_frf_h5(tmp_path / "a.h5", frd)
    back = read_frf_h5(p)
    assert back.name == "sdof" and np.array_equal(_h(back), _h(frd))
    for path in (p, write_frf_csv(tmp_path / "a.csv", frd), write_uff58(tmp_path / "a.uff", frd)):
        s = load_structure(path)
        assert isinstance(s, hc.structures.MeasuredStructure) and not s.has_model
        assert np.max(np.abs(_h(s.frd) / _h(frd) - 1)) < 1e-10


def test_h5_state_space_structure(tmp_path):
    import h5py

    from hinf_casadi.io import h5codec

    sys = hc.chain_structure([1.0, 0.5], [1e6, 2e6], [0.01, 0.01])
    path = str(tmp_path / "ss.h5")
    with h5py.File(path, "w") as fh:
        h5codec.write(fh, "structure", sys, "structure")
    got = load_structure(path)
    assert got.has_model and np.array_equal(got.state_space().A, sys.A)
    rec = ct.ss(sys.A, sys.B, sys.C[:1] * 0 + np.eye(4)[:1], [[0.0]])  # output x_0: receptance
    with h5py.File(path, "w") as fh:
        h5codec.write(fh, "structure", rec, "structure")
    with pytest.raises(hc.ParameterError, match=r"ss\.h5: .*looks like a receptance"):
        load_structure(path)


def test_load_structure_rejects(tmp_path):
    with pytest.raises(hc.ParameterError, match="unknown structure file extension"):
        load_structure(_write(tmp_path / "a.mat", "x"))
    with pytest.raises(hc.ParameterError, match="no such file"):
        load_structure(tmp_path / "missing.csv")
    import h5py

    path = str(tmp_path / "other.h5")
    with h5py.File(path, "w") as fh:
        fh.attrs["format"] = "something else"
    with pytest.raises(hc.ParameterError, match="neither an FRF file"):
        load_structure(path)
    assert os.path.exists(path)


def test_csv_header_unit_contradicting_the_data_raises(tmp_path):
    """An accelerance written under a mobility header is refused, naming both quantities."""
    sd = hc.SDOFStructure.paper()
    f = np.geomspace(5.0, 5e3, 400)
    acc = sd.accelerance(f)
    path = tmp_path / "wrong_unit.csv"
    rows = ["frequency [Hz], real [(m/s)/N], imag [(m/s)/N]"]
    rows += [f"{fi:.17g}, {h.real:.17g}, {h.imag:.17g}" for fi, h in zip(f, acc, strict=True)]
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(hc.ParameterError, match=r"states mobility.*look like an accelerance"):
        hc.io.read_frf_csv(path)
    # the same data under the right header read back to the model within 1e-12
    path.write_text("\n".join([rows[0].replace("(m/s)/N", "(m/s^2)/N"), *rows[1:]]) + "\n")
    got = hc.io.read_frf_csv(path)
    np.testing.assert_allclose(got.frdata[0, 0], acc, rtol=1e-12)
