"""Measured FRFs from files: CSV, universal file format dataset 58 (UFF58), HDF5.

Every reader returns a :class:`control.FrequencyResponseData` of the *accelerance*
(m/s^2)/N with ``omega`` in rad/s, input ``f`` and output ``a_1``, validated by
:func:`hinf_casadi.frd.validate_frd` (increasing frequencies, finite values, slopes of an
accelerance). Errors name the file, the line and the column.

CSV (:func:`read_frf_csv`, :func:`write_frf_csv`)::

    # any comment line; "# name: plate B" names the FRF
    frequency [Hz], real [(m/s^2)/N], imag [(m/s^2)/N]
    10.0, -3.9e-4, 1.2e-6
    ...

The header row names the columns with their units in brackets: ``frequency`` in ``Hz``,
``kHz`` or ``rad/s``, then either ``real`` and ``imag`` or ``magnitude`` (in the FRF unit,
or ``dB re`` it) and ``phase`` (``deg`` or ``rad``). The FRF unit is
numerator/denominator with numerator ``m/s^2``, ``mm/s^2``, ``g`` (acceleration),
``m/s``, ``mm/s`` (velocity: a mobility, multiplied by j w) or ``m``, ``mm``, ``um``
(displacement: a receptance, multiplied by (j w)^2), denominator ``N``, ``kN`` or
``lbf``. A stated mobility or receptance is converted; the slope check then verifies
that the data agree with the stated unit. Delimiter: comma, semicolon or tab.

UFF58 (:func:`read_uff58`): a small reader of the ASCII dataset 58 (records 1-12, the
four data layouts of record 12 in single and double precision), which knows line and
column of every field; the binary variant 58b is read through the optional ``pyuff``
package. The ordinate's specific data types (8 displacement, 11 velocity, 12
acceleration; 13 excitation force) give the quantity, converted to an accelerance as
for CSV; a unit label ``g`` scales by 9.80665.

HDF5 (:func:`save_frf_h5`, :func:`read_frf_h5`): attributes ``format =
"hinf_casadi.frf"``, ``version``, datasets ``frequency_hz`` and ``response`` (complex,
(m/s^2)/N). :func:`load_structure` also reads an HDF5 file with a state-space
``structure`` node (the design archive's codec).
"""

from __future__ import annotations

import math
import os
import re

import control as ct
import numpy as np

from .._atomic import atomic_write
from ..exceptions import ParameterError
from ..structures import as_structure, validate_frd
from ..structures.kind import SLOPE_TOL_DATA, classify_slopes, frf_slopes
from .h5codec import Corrupt, read

__all__ = ["read_frf_csv", "write_frf_csv", "read_uff58", "write_uff58", "save_frf_h5",
           "read_frf_h5", "load_structure", "FRF_FORMAT"]

#: ``format`` attribute of an FRF HDF5 file.
FRF_FORMAT = "hinf_casadi.frf"
_H5_VERSION = 1
_G = 9.80665
_LBF = 4.4482216152605

_NUM_UNITS = {
    # name: (power of j w that turns it into an acceleration, scale to SI)
    "m/s^2": (0, 1.0), "m/s2": (0, 1.0), "m/s²": (0, 1.0), "m s^-2": (0, 1.0),
    "mm/s^2": (0, 1e-3), "mm/s2": (0, 1e-3), "mm/s²": (0, 1e-3), "g": (0, _G),
    "m/s": (1, 1.0), "mm/s": (1, 1e-3),
    "m": (2, 1.0), "mm": (2, 1e-3), "um": (2, 1e-6), "µm": (2, 1e-6), "μm": (2, 1e-6),
}
_DEN_UNITS = {"n": 1.0, "kn": 1e3, "lbf": _LBF}
_QUANTITY = {0: "accelerance", 1: "mobility", 2: "receptance"}


def _err(path, line=None, column=None, what=""):
    loc = os.fspath(path)
    if line is not None:
        loc += f", line {line}"
    if column is not None:
        loc += f", column {column}"
    return ParameterError(f"{loc}: {what}")


def _frf_unit(text: str):
    """(power, scale, quantity) of an FRF unit like '(m/s^2)/N'; None if not recognised."""
    u = text.strip().replace(" ", "")
    if "/" not in u:
        return None
    num, den = u.rsplit("/", 1)
    num = num.strip()
    if num.startswith("(") and num.endswith(")"):
        num = num[1:-1]
    key = num.lower() if num.lower() != "g" else "g"
    ent = _NUM_UNITS.get(num) or _NUM_UNITS.get(key)
    dsc = _DEN_UNITS.get(den.lower())
    if ent is None or dsc is None:
        return None
    power, scale = ent
    return power, scale / dsc, _QUANTITY[power]


def _to_accelerance(power, scale, w, h):
    return h * scale * (1j * w) ** power


def _check_stated_quantity(path, line, w, h, quantity, unit_text):
    """Raise when the data, as read, clearly measure another quantity than the header says.

    The end slopes of the raw values are classified (:func:`frf_kind`); a clear match
    with a different quantity (e.g. an accelerance under a ``(m/s)/N`` header) is an
    error, since converting it would silently give a wrong structure.
    """
    if quantity == "accelerance":   # nothing converted: validate_frd checks the result
        return
    lo, hi = frf_slopes(w / (2 * math.pi), h)
    kind = classify_slopes(lo, hi, SLOPE_TOL_DATA)
    if kind == "unclear" or kind.startswith(quantity):
        return
    raise _err(path, line, 2, f"the header states {quantity} ({unit_text}), but the data "
                              f"look like an {kind.split(' (')[0]} (end slopes {lo:+.0f} and "
                              f"{hi:+.0f} dB/decade); fix the unit in the header")


def _finish(path, w, h, name, where=None):
    frd = ct.frd(h.reshape(1, 1, -1), w, inputs="f", outputs="a_1", name=name)
    return validate_frd(frd, name=where or os.fspath(path))


# ========================================================================== CSV

_COL = re.compile(r"^\s*([A-Za-z_ ]+?)\s*(?:\[(.*)\])?\s*$")


def read_frf_csv(path, *, name: str | None = None) -> ct.FrequencyResponseData:
    """Read a driving-point FRF from a CSV file with units in the header (module docstring).

    Parameters
    ----------
    path : str or os.PathLike
    name : str, optional
        Name of the FRD (default: ``# name:`` in the file, else the file's stem).

    Returns
    -------
    control.FrequencyResponseData
        Accelerance (m/s^2)/N at the frequencies of the file (rad/s).

    Raises
    ------
    ParameterError
        Naming file, line and column: a missing or unknown header or unit, a cell that is
        not a number, NaN, a frequency that is not > 0, non-increasing or duplicate
        frequencies, or data whose slopes do not match the stated unit.
    """
    path = os.fspath(path)
    with open(path, encoding="utf-8-sig") as fh:
        lines = fh.read().splitlines()
    meta_name = None
    header = None
    rows = []
    for ln, raw in enumerate(lines, start=1):
        text = raw.strip()
        if not text:
            continue
        if text.startswith("#"):
            m = re.match(r"#\s*name\s*:\s*(.+)$", text, re.I)
            if m:
                meta_name = m.group(1).strip()
            continue
        if header is None:
            header = (ln, text)
            continue
        rows.append((ln, text))
    if header is None:
        raise _err(path, what="no header row; expected e.g. 'frequency [Hz], real [(m/s^2)/N], "
                              "imag [(m/s^2)/N]'")
    hln, htext = header
    delim = ";" if ";" in htext else ("\t" if "\t" in htext else ",")
    cols = [c.strip() for c in htext.split(delim)]
    if len(cols) != 3:
        raise _err(path, hln, what=f"header has {len(cols)} columns ({htext!r}); expected 3: "
                                   "frequency and real/imag or magnitude/phase")
    parsed = []
    for ci, c in enumerate(cols, start=1):
        m = _COL.match(c)
        if not m:
            raise _err(path, hln, ci, f"cannot read column header {c!r}; expected 'name [unit]'")
        nm, unit = m.group(1).strip().lower(), (m.group(2) or "").strip()
        parsed.append((nm, unit))
    fname, funit = parsed[0]
    if not fname.startswith("freq"):
        raise _err(path, hln, 1, f"first column is {cols[0]!r}; expected 'frequency [Hz]'")
    fscale = {"hz": 2 * math.pi, "khz": 2e3 * math.pi, "rad/s": 1.0}.get(funit.lower())
    if fscale is None:
        raise _err(path, hln, 1, f"frequency unit {funit!r}; allowed: Hz, kHz, rad/s (in "
                                 "brackets, e.g. 'frequency [Hz]')")
    n2, n3 = parsed[1][0], parsed[2][0]
    if n2.startswith("re") and n3.startswith("im"):
        form = "ri"
    elif n2.startswith("mag") and n3.startswith("ph"):
        form = "mp"
    else:
        raise _err(path, hln, 2, f"columns {cols[1]!r}, {cols[2]!r}; expected 'real', 'imag' "
                                 "or 'magnitude', 'phase'")
    u2 = parsed[1][1]
    db = False
    if form == "mp" and u2.lower().startswith("db"):
        db = True
        u2 = re.sub(r"^db\s*(re\s*)?", "", u2, flags=re.I)
    unit = _frf_unit(u2)
    if unit is None:
        raise _err(path, hln, 2, f"FRF unit {parsed[1][1]!r} not recognised; allowed: "
                                 "numerator/denominator with numerator m/s^2, mm/s^2, g, m/s, "
                                 "mm/s, m, mm, um and denominator N, kN, lbf, e.g. "
                                 "'[(m/s^2)/N]'")
    if form == "ri":
        if parsed[2][1] and _frf_unit(parsed[2][1]) != unit:
            raise _err(path, hln, 3, f"unit {parsed[2][1]!r} differs from column 2's "
                                     f"{parsed[1][1]!r}")
        pscale = None
    else:
        pscale = {"deg": math.pi / 180, "degree": math.pi / 180, "degrees": math.pi / 180,
                  "rad": 1.0}.get(parsed[2][1].lower())
        if pscale is None:
            raise _err(path, hln, 3, f"phase unit {parsed[2][1]!r}; allowed: deg, rad")
    if not rows:
        raise _err(path, hln, what="no data rows after the header")
    vals = np.empty((len(rows), 3))
    prev = None
    for r, (ln, text) in enumerate(rows):
        cells = [c.strip() for c in text.split(delim)]
        if len(cells) != 3:
            raise _err(path, ln, what=f"{len(cells)} columns; expected 3 ({htext})")
        for ci, cell in enumerate(cells, start=1):
            try:
                x = float(cell)
            except ValueError:
                raise _err(path, ln, ci, f"{cell!r} is not a number ({cols[ci - 1]})") from None
            if not math.isfinite(x):
                raise _err(path, ln, ci, f"{cell!r} ({cols[ci - 1]}); allowed: finite numbers")
            vals[r, ci - 1] = x
        fr = vals[r, 0]
        if fr <= 0:
            raise _err(path, ln, 1, f"frequency {fr!r} {funit}; allowed: > 0 (drop a DC bin)")
        if prev is not None and fr <= prev[1]:
            what = "duplicate" if fr == prev[1] else "non-increasing"
            raise _err(path, ln, 1, f"{what} frequency {fr!r} {funit} after {prev[1]!r} "
                                    f"{funit} on line {prev[0]}; allowed: strictly increasing")
        prev = (ln, fr)
    w = vals[:, 0] * fscale
    if form == "ri":
        h = vals[:, 1] + 1j * vals[:, 2]
    else:
        mag = 10 ** (vals[:, 1] / 20) if db else vals[:, 1]
        if np.any(mag < 0):
            r = int(np.flatnonzero(mag < 0)[0])
            raise _err(path, rows[r][0], 2, f"negative magnitude {vals[r, 1]!r}")
        h = mag * np.exp(1j * vals[:, 2] * pscale)
    power, scale, quantity = unit
    _check_stated_quantity(path, hln, w, h, quantity, parsed[1][1])
    h = _to_accelerance(power, scale, w, h)
    stem = os.path.splitext(os.path.basename(path))[0]
    where = f"{path} (stated: {quantity} in {parsed[1][1]})"
    return _finish(path, w, h, name or meta_name or stem, where=where)


def write_frf_csv(path, frd, *, form: str = "real_imag", overwrite: bool = False) -> str:
    """Write an accelerance FRD as CSV (atomically) in the format :func:`read_frf_csv` reads.

    Parameters
    ----------
    path : str or os.PathLike
    frd : control.FrequencyResponseData
        SISO accelerance (m/s^2)/N.
    form : {"real_imag", "mag_phase"}
        Columns real/imag or magnitude/phase (deg).
    overwrite : bool
        Replace an existing file.

    Returns
    -------
    str
        Absolute path of the CSV file.
    """
    if form not in ("real_imag", "mag_phase"):
        raise ParameterError(f"form = {form!r}; allowed: 'real_imag', 'mag_phase'")
    w = np.asarray(frd.omega, dtype=float)
    h = np.asarray(frd.frdata)[0, 0]
    f = w / (2 * math.pi)
    name = getattr(frd, "name", "") or ""

    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write("# hinf_casadi FRF: driving-point accelerance at the actuator point\n")
            if name and not name.startswith("sys["):
                fh.write(f"# name: {name}\n")
            if form == "real_imag":
                fh.write("frequency [Hz],real [(m/s^2)/N],imag [(m/s^2)/N]\n")
                for fi, hi in zip(f, h, strict=True):
                    fh.write(f"{float(fi)!r},{float(hi.real)!r},{float(hi.imag)!r}\n")
            else:
                fh.write("frequency [Hz],magnitude [(m/s^2)/N],phase [deg]\n")
                for fi, hi in zip(f, h, strict=True):
                    fh.write(f"{float(fi)!r},{float(abs(hi))!r},"
                             f"{math.degrees(float(np.angle(hi)))!r}\n")

    return atomic_write(path, write, overwrite=overwrite)


# ========================================================================= UFF58

#: record 12 layouts: (ord_data_type, even) -> field widths of one repeat, fields per value
_LAYOUT = {
    (2, True): ((13,) * 6, 1), (2, False): ((13,) * 6, 2),
    (5, True): ((13,) * 6, 2), (5, False): ((13,) * 6, 3),
    (4, True): ((20,) * 4, 1), (4, False): ((13, 20, 13, 20), 2),
    (6, True): ((20,) * 4, 2), (6, False): ((13, 20, 20), 3),
}
_SPEC = {8: "receptance", 11: "mobility", 12: "accelerance"}
_POWER = {"accelerance": 0, "mobility": 1, "receptance": 2}


def _field(path, ln, line, a, b, kind, what):
    text = line[a:b]
    try:
        return int(text) if kind == "i" else float(text.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise _err(path, ln, a + 1, f"{what}: {text.strip()!r} is not "
                                    f"{'an integer' if kind == 'i' else 'a number'}") from None


def _uff_blocks(path, lines):
    """(start line index, type string) of each dataset: '-1', type, ..., '-1'."""
    out = []
    i = 0
    n = len(lines)
    while i < n:
        if lines[i].strip() == "-1" and i + 1 < n:
            typ = lines[i + 1][:6].strip()
            extra = lines[i + 1][6:7].lower()
            if extra == "b":  # binary data follow: the whole file is left to pyuff
                out.append((i, typ + "b", None))
                return out
            j = i + 2
            while j < n and lines[j].strip() != "-1":
                j += 1
            if j >= n:
                raise _err(path, i + 1, 1, f"dataset {typ} is not terminated by '-1'")
            out.append((i, typ, j))
            i = j + 1
        else:
            i += 1
    return out


def _parse58(path, lines, start, end):
    """Fields of one ASCII dataset 58 (lines start = '-1' ... end = '-1'), with locations."""
    L = start + 2  # index of record 1
    if end - L < 11:
        raise _err(path, start + 2, what="dataset 58 ends before record 11")
    r6 = lines[L + 5].ljust(80)
    r7 = lines[L + 6].ljust(69)
    ln6, ln7 = L + 6, L + 7
    ds = {
        "func_type": _field(path, ln6, r6, 0, 5, "i", "record 6 function type"),
        "rsp_node": _field(path, ln6, r6, 41, 51, "i", "record 6 response node"),
        "rsp_dir": _field(path, ln6, r6, 51, 55, "i", "record 6 response direction"),
        "ref_node": _field(path, ln6, r6, 66, 76, "i", "record 6 reference node"),
        "ref_dir": _field(path, ln6, r6, 76, 80, "i", "record 6 reference direction"),
        "ord_type": _field(path, ln7, r7, 0, 10, "i", "record 7 ordinate data type"),
        "n": _field(path, ln7, r7, 10, 20, "i", "record 7 number of values"),
        "even": _field(path, ln7, r7, 20, 30, "i", "record 7 abscissa spacing"),
        "xmin": _field(path, ln7, r7, 30, 43, "f", "record 7 abscissa minimum"),
        "dx": _field(path, ln7, r7, 43, 56, "f", "record 7 abscissa increment"),
        "id1": lines[L].strip(),
    }
    for key, off in (("abscissa", 7), ("ordinate", 8), ("denominator", 9)):
        rec = lines[L + off].ljust(68)
        ds[key] = (_field(path, L + off + 1, rec, 0, 10, "i", f"record {off + 1} data type"),
                   rec[47:67].strip())
    layout = _LAYOUT.get((ds["ord_type"], ds["even"] == 1))
    if layout is None:
        raise _err(path, ln7, 1, f"ordinate data type {ds['ord_type']} with spacing "
                                 f"{ds['even']}; allowed: types 2, 4, 5, 6 and spacing 0 or 1")
    widths, per = layout
    values, where = [], []
    for li in range(L + 11, end):
        line = lines[li]
        pos = 0
        for wd in widths:
            if pos >= len(line.rstrip("\n")) or not line[pos:pos + wd].strip():
                break
            values.append(_field(path, li + 1, line, pos, pos + wd, "f", "record 12 value"))
            where.append((li + 1, pos + 1))
            pos += wd
    need = ds["n"] * per
    if len(values) != need:
        raise _err(path, L + 12, what=f"record 12 has {len(values)} values; record 7 announces "
                                      f"{ds['n']} points x {per} = {need}")
    vals = np.asarray(values)
    loc = np.asarray(where)
    cplx = ds["ord_type"] in (5, 6)
    if ds["even"] == 1:
        x = ds["xmin"] + ds["dx"] * np.arange(ds["n"])
        xloc = np.tile([[ln7, 44]], (ds["n"], 1))
        y = vals[0::2] + 1j * vals[1::2] if cplx else vals.astype(complex)
        yloc = loc[0::per]
    else:
        x = vals[0::per]
        xloc = loc[0::per]
        y = vals[1::per] + 1j * vals[2::per] if cplx else vals[1::per].astype(complex)
        yloc = loc[1::per]
    ds.update(x=x, y=y, xloc=xloc, yloc=yloc)
    return ds


def _read_binary58(path, index):
    try:
        import pyuff
    except ImportError:
        raise _err(
            path,
            what="binary dataset 58b; install the optional 'pyuff' package to read "
            "it (pip install 'hinf_casadi[frf]'), or export ASCII UFF58",
        ) from None
    sets = pyuff.UFF(os.fspath(path)).read_sets()
    sets = [sets] if isinstance(sets, dict) else list(sets)
    sets = [s for s in sets if s.get("type") == 58]
    if not sets:
        raise _err(path, what="no dataset 58 found")
    i = _pick(path, [(k, s.get("rsp_node"), s.get("rsp_dir"), s.get("ref_node"),
                      s.get("ref_dir")) for k, s in enumerate(sets)], index)
    s = sets[i]
    return {"func_type": s["func_type"], "rsp_node": s["rsp_node"], "rsp_dir": s["rsp_dir"],
            "ref_node": s["ref_node"], "ref_dir": s["ref_dir"], "id1": s.get("id1", ""),
            "abscissa": (s.get("abscissa_spec_data_type", 0),
                         s.get("abscissa_axis_units_lab", "")),
            "ordinate": (s.get("ordinate_spec_data_type", 0),
                         s.get("ordinate_axis_units_lab", "")),
            "denominator": (s.get("orddenom_spec_data_type", 0),
                            s.get("orddenom_axis_units_lab", "")),
            "x": np.asarray(s["x"], dtype=float), "y": np.asarray(s["data"], dtype=complex),
            "xloc": None, "yloc": None}, i


def _pick(path, listing, index):
    if index is None:
        if len(listing) > 1:
            desc = "; ".join(f"[{k}] response node {rn} dir {rd}, reference node {fn} dir {fd}"
                             for k, rn, rd, fn, fd in listing)
            raise _err(path, what=f"{len(listing)} FRF datasets (58); pass index= to choose: "
                                  + desc)
        return 0
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) \
            or not 0 <= index < len(listing):
        raise _err(path, what=f"index = {index!r}; allowed: 0..{len(listing) - 1}")
    return int(index)


def read_uff58(path, *, index: int | None = None, driving_point: bool = True,
               name: str | None = None) -> ct.FrequencyResponseData:
    """Read a driving-point FRF from a universal file (dataset 58; module docstring).

    Parameters
    ----------
    path : str or os.PathLike
    index : int, optional
        Which dataset 58 (0-based among them) when the file holds several.
    driving_point : bool
        Require the response node and direction to equal the reference's (the robustness
        check needs the FRF at the actuator point); ``False`` accepts a transfer FRF.
    name : str, optional
        Name of the FRD (default: the file's stem and dataset index).

    Returns
    -------
    control.FrequencyResponseData
        Accelerance (m/s^2)/N of the chosen dataset, omega in rad/s.

    Raises
    ------
    ParameterError
        Naming file, line and column (ASCII): malformed records, a function that is not an
        FRF, a non-force denominator, NaN, non-increasing frequencies, data whose slopes do
        not match the stated quantity.
    """
    path = os.fspath(path)
    with open(path, "rb") as fh:
        raw = fh.read()
    text = raw.decode("latin-1")
    lines = text.splitlines()
    blocks = _uff_blocks(path, lines)
    b58 = [(s, t, e) for s, t, e in blocks if t.rstrip("b") == "58"]
    if not b58:
        raise _err(path, what="no dataset 58 (function at nodal DOF) found"
                   + (f"; datasets present: {sorted({t for _, t, _ in blocks})}" if blocks else
                      "; not a universal file"))
    binary = any(t.endswith("b") for _, t, _ in b58)
    if binary:
        ds, i = _read_binary58(path, index)
    else:
        parsed = [_parse58(path, lines, s, e) for s, _, e in b58]
        i = _pick(path, [(k, d["rsp_node"], d["rsp_dir"], d["ref_node"], d["ref_dir"])
                         for k, d in enumerate(parsed)], index)
        ds = parsed[i]
    start_line = None if binary else b58[i][0] + 1  # the '-1' line before the dataset

    def rec(r):
        """Line of record r of the dataset (None in a binary file)."""
        return None if start_line is None else start_line + 1 + r
    if ds["func_type"] != 4:
        raise _err(path, rec(6), rec(6) and 1, f"function type {ds['func_type']}; allowed: 4 "
                                            "(frequency response function)")
    if driving_point and (ds["rsp_node"] != ds["ref_node"]
                          or abs(ds["rsp_dir"]) != abs(ds["ref_dir"])):
        raise _err(path, rec(6), rec(6) and 42,
                   f"a transfer FRF (response node {ds['rsp_node']} dir {ds['rsp_dir']}, "
                   f"reference node {ds['ref_node']} dir {ds['ref_dir']}); the structure must be "
                   "the driving point at the actuator (pass driving_point=False to accept it)")
    den_type, _ = ds["denominator"]
    if den_type not in (0, 1, 9, 13):
        raise _err(path, rec(10), rec(10) and 1, f"ordinate denominator data type {den_type}; "
                                             "allowed: 13 (excitation force), 9 (reaction "
                                             "force) or 0/1 (unknown)")
    num_type, num_unit = ds["ordinate"]
    if num_type not in (0, 1, 8, 11, 12):
        raise _err(path, rec(9), rec(9) and 1, f"ordinate data type {num_type}; allowed: 12 "
                                            "(acceleration), 11 (velocity), 8 (displacement), "
                                            "0/1 (unknown: an accelerance is assumed)")
    quantity = _SPEC.get(num_type, "accelerance")
    ab_type, ab_unit = ds["abscissa"]
    wscale = 1.0 if "rad" in ab_unit.lower() else 2 * math.pi
    x, y = ds["x"], ds["y"]
    bad = np.flatnonzero(~np.isfinite(y))
    if bad.size:
        k = int(bad[0])
        loc = ds["yloc"][k] if ds["yloc"] is not None else (None, None)
        raise _err(path, loc[0], loc[1], f"value {k} ({x[k]:.6g} Hz) is {y[k]!r}; allowed: "
                                         "finite")
    for k in range(x.size):
        if not math.isfinite(x[k]) or x[k] <= 0 or (k and x[k] <= x[k - 1]):
            loc = ds["xloc"][k] if ds["xloc"] is not None else (None, None)
            what = ("frequency must be finite and > 0" if not (math.isfinite(x[k]) and x[k] > 0)
                    else ("duplicate" if x[k] == x[k - 1] else "non-increasing")
                    + f" frequency after {x[k - 1]!r}")
            raise _err(path, loc[0], loc[1], f"abscissa value {k} = {x[k]!r}: {what}")
    scale = _G if num_unit.strip().lower() in ("g", "g/n") else 1.0
    w = x * wscale
    h = _to_accelerance(_POWER[quantity], scale, w, y)
    stem = os.path.splitext(os.path.basename(path))[0]
    where = f"{path} (dataset 58 [{i}], stated: {quantity})"
    return _finish(path, w, h, name or f"{stem}[{i}]", where=where)


def write_uff58(path, frd, *, node: int = 1, direction: int = 3, overwrite: bool = False) -> str:
    """Write an accelerance FRD as an ASCII UFF58 driving-point FRF (needs ``pyuff``).

    Parameters
    ----------
    path : str or os.PathLike
    frd : control.FrequencyResponseData
        SISO accelerance (m/s^2)/N.
    node, direction : int
        Node and direction of the driving point (response = reference).
    overwrite : bool
        Replace an existing file.

    Returns
    -------
    str
        Absolute path of the UFF58 file.
    """
    try:
        import pyuff
    except ImportError:
        raise ParameterError("write_uff58 needs the optional 'pyuff' package: pip install "
                             "'hinf_casadi[frf]'") from None
    f = np.asarray(frd.omega, dtype=float) / (2 * math.pi)
    h = np.asarray(frd.frdata)[0, 0].astype(complex)

    def write(tmp):
        os.unlink(tmp)  # pyuff creates the file itself
        ds = pyuff.prepare_58(
            binary=0, id1="hinf_casadi driving-point accelerance", func_type=4,
            rsp_node=node, rsp_dir=direction, ref_node=node, ref_dir=direction, data=h, x=f,
            abscissa_spacing=0, abscissa_spec_data_type=18, abscissa_axis_units_lab="Hz",
            ordinate_spec_data_type=12, ordinate_axis_units_lab="m/s^2",
            orddenom_spec_data_type=13, orddenom_axis_units_lab="N", rsp_ent_name="plate",
            ref_ent_name="plate")
        pyuff.UFF(tmp).write_sets(ds, mode="overwrite")

    return atomic_write(path, write, overwrite=overwrite)


# ========================================================================== HDF5


def save_frf_h5(path, frd, *, overwrite: bool = False) -> str:
    """Save an accelerance FRD to HDF5 (atomically; module docstring for the layout).

    Parameters
    ----------
    path : str or os.PathLike
    frd : control.FrequencyResponseData
        SISO accelerance (m/s^2)/N.
    overwrite : bool
        Replace an existing file.

    Returns
    -------
    str
        Absolute path of the HDF5 file.
    """
    import h5py

    validate_frd(frd)
    f = np.asarray(frd.omega, dtype=float) / (2 * math.pi)
    h = np.asarray(frd.frdata)[0, 0].astype(complex)
    name = getattr(frd, "name", "") or ""

    def write(tmp):
        with h5py.File(tmp, "w") as fh:
            fh.attrs["format"] = FRF_FORMAT
            fh.attrs["version"] = _H5_VERSION
            fh.attrs["quantity"] = "accelerance (force -> acceleration at the actuator point)"
            fh.attrs["name"] = name
            d = fh.create_dataset("frequency_hz", data=f)
            d.attrs["units"] = "Hz"
            d = fh.create_dataset("response", data=h)
            d.attrs["units"] = "(m/s^2)/N"

    return atomic_write(path, write, overwrite=overwrite)


def read_frf_h5(path) -> ct.FrequencyResponseData:
    """Read an FRD written by :func:`save_frf_h5`.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    control.FrequencyResponseData

    Raises
    ------
    ParameterError
        Not an FRF file, a missing dataset or a bad value (naming the dataset and index).
    """
    import h5py

    path = os.fspath(path)
    try:
        fh = h5py.File(path, "r")
    except OSError as e:
        raise _err(path, what=f"not an HDF5 file ({e})") from None
    with fh:
        fmt = fh.attrs.get("format")
        fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
        if fmt != FRF_FORMAT:
            raise _err(path, what=f"format attribute {fmt!r}; allowed: {FRF_FORMAT!r}")
        ver = int(fh.attrs.get("version", 0))
        if ver > _H5_VERSION:
            raise _err(path, what=f"version {ver} is newer than this reader ({_H5_VERSION})")
        for key in ("frequency_hz", "response"):
            if key not in fh:
                raise _err(path, what=f"dataset {key!r} is missing")
        f = np.asarray(fh["frequency_hz"][()], dtype=float).ravel()
        h = np.asarray(fh["response"][()]).astype(complex).ravel()
        name = fh.attrs.get("name", "")
        name = name.decode() if isinstance(name, bytes) else str(name)
    if f.size != h.size:
        raise _err(path, what=f"'frequency_hz' has {f.size} values, 'response' {h.size}")
    return _finish(path, 2 * math.pi * f, h,
                   name or os.path.splitext(os.path.basename(path))[0],
                   where=f"{path} (datasets 'frequency_hz', 'response')")


def load_structure(path):
    """A structure from a file, by extension: ``.csv``, ``.uff``/``.unv``, ``.h5``/``.hdf5``.

    For the command line's ``check --structure FILE``. An ``.h5`` file is either an FRF
    (:func:`save_frf_h5`) or holds a state-space ``structure`` node (the archive codec).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Structure
        A driving-point accelerance at the actuator point: a
        :class:`~hinf_casadi.structures.MeasuredStructure` for FRF files, the stored
        structure (any archived form) for a ``structure`` node.

    Raises
    ------
    ParameterError
        An unknown extension or a bad file (naming file, line and column).
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ParameterError(f"{path}: no such file")
    ext = os.path.splitext(path)[1].lower()
    if ext in (".csv", ".txt"):
        return as_structure(read_frf_csv(path))
    if ext in (".uff", ".unv", ".uf"):
        return as_structure(read_uff58(path))
    if ext in (".h5", ".hdf5"):
        import h5py

        with h5py.File(path, "r") as fh:
            fmt = fh.attrs.get("format")
            fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
            has_ss = "structure" in fh
        if fmt == FRF_FORMAT:
            return as_structure(read_frf_h5(path))
        if has_ss:
            with h5py.File(path, "r") as fh:
                try:
                    sys = read(fh["structure"], "structure")
                except (Corrupt, KeyError) as e:
                    raise _err(path, what=f"node 'structure' is corrupted ({e})") from None
            try:
                return as_structure(sys)
            except ParameterError as e:
                raise _err(path, what=str(e)) from None
        raise _err(path, what=f"neither an FRF file (format {FRF_FORMAT!r}) nor a file with a "
                              "state-space 'structure' node")
    raise ParameterError(f"{path}: unknown structure file extension {ext!r}; allowed: .csv, "
                         ".uff/.unv, .h5/.hdf5")
