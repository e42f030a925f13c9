"""HDF5 design archives: one self-describing file per :class:`~hinf_casadi.Design`.

A file holds the actuator, virtual structure and uncertainty of eqs (1)-(14),
the weights Q, R and the generalized plant of eqs (15)-(18), the controller
(A, B, C, D and signal names), the certified gamma = ||F_l(G, K)||_inf with
its solver claim, the synthesis settings, optionally a robustness report, and
the frequency responses of the paper's Fig. 6 (SDOF object of Section 4.1,
actuator errors (ErK, ErC) = (0, 0) and (+50 %, -50 %)).

Layout (every node carries a ``kind`` attribute; physical quantities a
``units`` attribute)::

    /                     attrs: format, schema_version, created_utc,
                                 hinf_casadi_version, sha256
    /provenance           attrs: python, platform, <dependency> versions
    /design               kind = "dataclass", class = hinf_casadi.design:Design
    /design/controller    kind = "statespace": A, B, C, D, inputs, outputs, states, name, dt
    /design/plant         kind = "dataclass" (GeneralizedPlant) ...
    /robustness           optional, a registered dataclass (RobustnessReport)
    /frf                  optional, :class:`PaperFRF`

The mapping is explicit and generic: ``None``, bools, ints, floats (NaN and
inf included), complex numbers, strings, numpy arrays (numeric, boolean,
complex or unicode), lists, tuples, dicts with string keys,
:class:`control.StateSpace` and the frozen dataclasses in an allow-list
(:data:`ALLOWED_DATACLASSES`, extendable by :func:`register_dataclass`).
Nothing is ever pickled and loading never imports a class outside the
allow-list.

Saves are atomic: the file is written to a temporary file in the target's
directory, flushed, fsync'ed and renamed over the target (``os.replace``; a
hard link when the target must not be clobbered), so a writer killed at any
moment leaves either the old file or the new one, never a partial target.
A SHA-256 digest of the whole content, stored in the file, lets
:func:`load_design` tell a corrupted file from a valid one.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import errno
import hashlib
import importlib
import json
import math
import os
import platform
import sys
import tempfile
import warnings
from dataclasses import dataclass, field

import control as ct
import h5py
import numpy as np

from .design import Design
from .exceptions import ArchiveError
from .models import ProofMassActuator, SDOFStructure

__all__ = [
    "SCHEMA_VERSION",
    "FORMAT",
    "ALLOWED_DATACLASSES",
    "ArchiveExistsError",
    "DesignArchive",
    "PaperFRF",
    "paper_frf",
    "register_dataclass",
    "save_design",
    "load_design",
    "load_archive",
]

#: Version of the file layout written by :func:`save_design`. Readers accept
#: files with a version <= theirs and reject newer ones with an ArchiveError.
SCHEMA_VERSION = 1

#: Value of the root ``format`` attribute that marks a file as ours.
FORMAT = "hinf_casadi.design"

_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"

#: Frozen dataclasses that may be stored and re-created, as "module:qualname".
#: A class listed here is imported lazily, only when a file refers to it, so an
#: entry for a module that is not installed is harmless. Adding a result type
#: to the archive is one line here (or a call to :func:`register_dataclass`).
ALLOWED_DATACLASSES: tuple[str, ...] = (
    "hinf_casadi.models:ProofMassActuator",
    "hinf_casadi.models:VirtualStructure",
    "hinf_casadi.models:SDOFStructure",
    "hinf_casadi.uncertainty:ActuatorUncertainty",
    "hinf_casadi.plant:GeneralizedPlant",
    "hinf_casadi.scaling:PlantScaling",
    "hinf_casadi.design:Design",
    "hinf_casadi.archive:PaperFRF",
    "hinf_casadi.robustness:RobustnessReport",
)

# Units of dataclass fields, keyed by "module:qualname". A field's own
# ``metadata={"units": ...}`` takes precedence over this table.
_UNITS: dict[str, dict[str, str]] = {
    "hinf_casadi.models:ProofMassActuator": {
        "mass": "kg", "stiffness": "N/m", "damping": "N s/m"},
    "hinf_casadi.models:VirtualStructure": {
        "mass": "kg", "stiffness": "N/m", "damping": "N s/m"},
    "hinf_casadi.models:SDOFStructure": {
        "mass": "kg", "stiffness": "N/m", "damping": "N s/m"},
    "hinf_casadi.uncertainty:ActuatorUncertainty": {"stiffness": "N/m", "damping": "N s/m"},
    "hinf_casadi.plant:GeneralizedPlant": {
        "Q": "s^2/m", "R": "1/N", "system": "SI (inputs N, outputs m/s^2 or weighted)"},
    "hinf_casadi.scaling:PlantScaling": {"time_scale": "rad/s", "u_scale": "N per scaled unit",
                                         "y_scale": "m/s^2 per scaled unit", "state_scale": "1"},
    "hinf_casadi.design:Design": {
        "controller": "input y' in m/s^2, output u in N",
        "gamma": "1 (closed-loop gain of the weighted channels)",
        "gamma_bound": "1 (closed-loop gain of the weighted channels)",
        "peak_frequency_hz": "Hz", "closed_loop_poles": "rad/s", "wall_time": "s"},
    "hinf_casadi.archive:PaperFRF": {
        "frequency_hz": "Hz", "errors": "1 (fractions of nominal k_0, c_0)",
        "open_loop": "(m/s^2)/N", "closed_loop": "(m/s^2)/N"},
    "hinf_casadi.robustness:RobustnessReport": {
        "margin": "1 (normalized Delta, box = 1)", "critical_frequency": "Hz",
        "critical_point": "1 (normalized Delta_k, Delta_c)", "delta_k": "1 (normalized)",
        "delta_c": "1 (normalized)", "max_real_part": "rad/s", "min_damping": "1",
        "reduction_db": "dB", "peak_frequency": "Hz", "worst_reduction_db": "dB",
        "worst_point": "1 (normalized Delta_k, Delta_c)", "worst_frequency": "Hz",
        "nominal_reduction_db": "dB", "box": "1 (normalized)", "band": "Hz", "timings": "s"},
}

_REGISTERED: dict[str, type] = {}

# Test hook: called as _test_hook(stage, temp_path) with stage "partial"
# (mid-write, the temporary file is incomplete) and "written" (complete,
# fsync'ed, not yet renamed). None in normal use.
_test_hook = None

_DEPENDENCIES = ("numpy", "scipy", "control", "slycot", "casadi", "cvxpy", "clarabel",
                 "h5py", "matplotlib")


class ArchiveExistsError(ArchiveError, FileExistsError):
    """The target file exists and ``overwrite`` is False (an ArchiveError and a FileExistsError)."""


class _Corrupt(Exception):
    """Internal: structural problem found while decoding (reported as 'corrupted')."""


@dataclass(frozen=True, eq=False)
class PaperFRF:
    """Frequency responses of the paper's Fig. 6 for one controller.

    Disturbance force f on the actual structure (N) to its acceleration at the
    actuator point a_1 (m/s^2), without control (``open_loop``) and with the
    controller (``closed_loop``, u = K a_1 as in Section 2.2), for actual
    actuators with stiffness and damping errors ``errors[i] = (ErK, ErC)``
    (fractions; the paper's Table 2 uses (0, 0) and (0.5, -0.5)).

    Attributes
    ----------
    frequency_hz : numpy.ndarray
        Frequencies in Hz, shape (nf,).
    errors : numpy.ndarray
        (ErK, ErC) fractions, shape (ncase, 2).
    open_loop, closed_loop : numpy.ndarray
        Complex FRFs in (m/s^2)/N, shape (ncase, nf).
    closed_loop_stable : numpy.ndarray
        Boolean, shape (ncase,): whether each closed loop is stable (the FRF of
        an unstable loop is not a steady-state response).
    structure : SDOFStructure
        The controlled object (Section 4.1).
    actuator : ProofMassActuator
        The nominal actuator (Table 1); case i uses ``actuator.with_errors(*errors[i])``.
    """

    frequency_hz: np.ndarray
    errors: np.ndarray
    open_loop: np.ndarray
    closed_loop: np.ndarray
    closed_loop_stable: np.ndarray
    structure: SDOFStructure
    actuator: ProofMassActuator


@dataclass(frozen=True, eq=False)
class DesignArchive:
    """Everything read back from a design file by :func:`load_archive`.

    Attributes
    ----------
    design : Design
    robustness : object or None
        The stored robustness report (a registered dataclass), if any.
    frf : PaperFRF or None
        The stored Fig. 6 frequency responses, if any.
    schema_version : int
    created_utc : str
        ISO 8601 creation time (UTC).
    versions : dict
        Package, Python and dependency versions of the writer.
    path : str
    """

    design: Design
    robustness: object | None
    frf: PaperFRF | None
    schema_version: int
    created_utc: str
    versions: dict = field(default_factory=dict)
    path: str = ""


# --------------------------------------------------------------------------- registry


def _class_key(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def register_dataclass(cls: type, units: dict[str, str] | None = None) -> type:
    """Allow a frozen dataclass to be stored in and loaded from design archives.

    Parameters
    ----------
    cls : type
        A frozen dataclass whose fields are themselves storable.
    units : dict, optional
        Units of its fields, written as ``units`` attributes.

    Returns
    -------
    type
        ``cls`` (so this can be used as a decorator).

    Raises
    ------
    TypeError
        If ``cls`` is not a frozen dataclass.
    """
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise TypeError(f"cls must be a dataclass type, got {cls!r}")
    if not cls.__dataclass_params__.frozen:
        raise TypeError(f"{cls.__qualname__} must be a frozen dataclass (frozen=True)")
    key = _class_key(cls)
    _REGISTERED[key] = cls
    if units:
        _UNITS[key] = {**_UNITS.get(key, {}), **dict(units)}
    return cls


def _allowed_key(cls: type) -> str | None:
    key = _class_key(cls)
    if key in _REGISTERED or key in ALLOWED_DATACLASSES:
        return key
    return None


def _resolve_class(key: str) -> type:
    """The class for an allow-listed key (lazy import); _Corrupt otherwise."""
    if key in _REGISTERED:
        return _REGISTERED[key]
    if key not in ALLOWED_DATACLASSES:
        raise _Corrupt(f"class {key!r} is not in the archive allow-list")
    mod, _, qual = key.partition(":")
    try:
        obj = importlib.import_module(mod)
        for part in qual.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise _Corrupt(f"class {key!r} cannot be imported in this installation ({exc})") from None
    return obj


# --------------------------------------------------------------------------- encoding


def _set_kind(node, kind: str, units: str | None = None) -> None:
    node.attrs["kind"] = kind
    if units:
        node.attrs["units"] = units


def _write(parent: h5py.Group, name: str, value, where: str, units: str | None = None) -> None:
    """Store ``value`` as child ``name`` of ``parent`` (``where`` names it in errors)."""
    if value is None:
        ds = parent.create_dataset(name, data=h5py.Empty("f8"))
        _set_kind(ds, "none")
    elif isinstance(value, (bool, np.bool_)):
        ds = parent.create_dataset(name, data=np.bool_(value))
        _set_kind(ds, "bool", units)
    elif isinstance(value, (int, np.integer)):
        iv = int(value)
        if not -(2**63) <= iv < 2**63:
            raise ValueError(f"{where} = {iv} does not fit in a 64-bit integer")
        ds = parent.create_dataset(name, data=np.int64(iv))
        _set_kind(ds, "int", units)
    elif isinstance(value, (float, np.floating)):
        ds = parent.create_dataset(name, data=np.float64(value))
        _set_kind(ds, "float", units)
    elif isinstance(value, (complex, np.complexfloating)):
        ds = parent.create_dataset(name, data=np.complex128(value))
        _set_kind(ds, "complex", units)
    elif isinstance(value, str):
        ds = parent.create_dataset(name, data=value, dtype=h5py.string_dtype("utf-8"))
        _set_kind(ds, "str", units)
    elif isinstance(value, np.ndarray):
        _write_array(parent, name, value, where, units)
    elif isinstance(value, (list, tuple)):
        grp = parent.create_group(name)
        _set_kind(grp, "list" if isinstance(value, list) else "tuple", units)
        grp.attrs["length"] = len(value)
        for i, item in enumerate(value):
            _write(grp, str(i), item, f"{where}[{i}]")
    elif isinstance(value, dict):
        grp = parent.create_group(name)
        _set_kind(grp, "dict", units)
        grp.attrs["length"] = len(value)
        for i, (key, item) in enumerate(value.items()):
            if not isinstance(key, str):
                raise TypeError(
                    f"{where} has a key {key!r} of type {type(key).__name__}; "
                    "only string keys can be archived"
                )
            _write(grp, str(i), item, f"{where}[{key!r}]")
            grp[str(i)].attrs["key"] = key
    elif isinstance(value, ct.StateSpace):
        _write_statespace(parent, name, value, where, units)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        _write_dataclass(parent, name, value, where, units)
    else:
        raise TypeError(
            f"{where} has type {type(value).__module__}.{type(value).__qualname__}, which the "
            "archive cannot store (allowed: None, bool, int, float, complex, str, numpy arrays, "
            "lists, tuples, dicts with str keys, control.StateSpace and allow-listed frozen "
            "dataclasses; see hinf_casadi.archive.register_dataclass)"
        )


def _write_array(parent, name, arr: np.ndarray, where: str, units) -> None:
    kind = arr.dtype.kind
    if kind in "biufc":
        ds = parent.create_dataset(name, data=arr)
        _set_kind(ds, "ndarray", units)
    elif kind == "U":
        ds = parent.create_dataset(name, data=arr.astype(object), dtype=h5py.string_dtype("utf-8"))
        _set_kind(ds, "ndarray_str", units)
    else:
        raise TypeError(
            f"{where} is a numpy array of dtype {arr.dtype}; allowed: bool, integer, float, "
            "complex or unicode string arrays"
        )
    ds.attrs["dtype"] = arr.dtype.str


def _write_statespace(parent, name, sys_: ct.StateSpace, where: str, units) -> None:
    grp = parent.create_group(name)
    _set_kind(grp, "statespace", units)
    n, m, p = sys_.nstates, sys_.ninputs, sys_.noutputs
    mats = {
        "A": np.asarray(sys_.A, dtype=float).reshape(n, n),
        "B": np.asarray(sys_.B, dtype=float).reshape(n, m),
        "C": np.asarray(sys_.C, dtype=float).reshape(p, n),
        "D": np.asarray(sys_.D, dtype=float).reshape(p, m),
    }
    for key, M in mats.items():
        _write(grp, key, M, f"{where}.{key}")
    _write(grp, "inputs", list(sys_.input_labels), f"{where}.inputs")
    _write(grp, "outputs", list(sys_.output_labels), f"{where}.outputs")
    _write(grp, "states", list(sys_.state_labels), f"{where}.states")
    _write(grp, "name", str(sys_.name), f"{where}.name")
    dt = sys_.dt
    _write(grp, "dt", dt if dt is None or isinstance(dt, bool) else float(dt), f"{where}.dt")


def _write_dataclass(parent, name, obj, where: str, units) -> None:
    cls = type(obj)
    key = _allowed_key(cls)
    if key is None:
        raise TypeError(
            f"{where} is a {cls.__module__}.{cls.__qualname__} dataclass, which is not in the "
            "archive allow-list (hinf_casadi.archive.ALLOWED_DATACLASSES; add it with "
            "hinf_casadi.archive.register_dataclass)"
        )
    grp = parent.create_group(name)
    _set_kind(grp, "dataclass", units)
    grp.attrs["class"] = key
    table = _UNITS.get(key, {})
    for f in dataclasses.fields(obj):
        unit = f.metadata.get("units", table.get(f.name)) if f.metadata else table.get(f.name)
        _write(grp, f.name, getattr(obj, f.name), f"{where}.{f.name}", unit)


# --------------------------------------------------------------------------- decoding


def _read(node, where: str):
    """Inverse of :func:`_write`; raises _Corrupt on anything unexpected."""
    kind = node.attrs.get("kind")
    if isinstance(kind, bytes):
        kind = kind.decode()
    if kind is None:
        raise _Corrupt(f"{where} has no 'kind' attribute")
    is_ds = isinstance(node, h5py.Dataset)
    scalar_kinds = {"none", "bool", "int", "float", "complex", "str", "ndarray", "ndarray_str"}
    if (kind in scalar_kinds) != is_ds:
        raise _Corrupt(f"{where}: node type does not match kind {kind!r}")
    if kind == "none":
        return None
    if kind in ("bool", "int", "float", "complex", "str"):
        if node.shape != ():
            raise _Corrupt(f"{where}: a {kind} must be a scalar dataset, found shape {node.shape}")
        if kind == "str":
            return node.asstr()[()]
        raw = node[()]
        conv = {"bool": bool, "int": int, "float": float, "complex": complex}[kind]
        return conv(raw)
    if kind == "ndarray":
        arr = np.asarray(node[()])
        dtype = np.dtype(str(node.attrs["dtype"]))
        return arr.astype(dtype, copy=False)
    if kind == "ndarray_str":
        raw = node.asstr()[()]
        return np.asarray(raw, dtype=object).astype(np.dtype(str(node.attrs["dtype"])))
    if kind in ("list", "tuple"):
        n = int(node.attrs["length"])
        if set(node.keys()) != {str(i) for i in range(n)}:
            raise _Corrupt(f"{where}: expected {n} items")
        items = [_read(node[str(i)], f"{where}[{i}]") for i in range(n)]
        return items if kind == "list" else tuple(items)
    if kind == "dict":
        n = int(node.attrs["length"])
        if set(node.keys()) != {str(i) for i in range(n)}:
            raise _Corrupt(f"{where}: expected {n} entries")
        out = {}
        for i in range(n):
            child = node[str(i)]
            key = str(child.attrs["key"])
            out[key] = _read(child, f"{where}[{key!r}]")
        return out
    if kind == "statespace":
        return _read_statespace(node, where)
    if kind == "dataclass":
        return _read_dataclass(node, where)
    raise _Corrupt(f"{where} has unknown kind {kind!r}")


def _read_statespace(grp, where: str) -> ct.StateSpace:
    parts = {k: _read(grp[k], f"{where}.{k}") for k in
             ("A", "B", "C", "D", "inputs", "outputs", "states", "name", "dt")}
    A, B, C, D = (np.asarray(parts[k], dtype=float) for k in "ABCD")
    n, m, p = len(parts["states"]), len(parts["inputs"]), len(parts["outputs"])
    if A.shape != (n, n) or B.shape != (n, m) or C.shape != (p, n) or D.shape != (p, m):
        raise _Corrupt(f"{where}: matrix shapes {A.shape}, {B.shape}, {C.shape}, {D.shape} do "
                       f"not match {n} states, {m} inputs, {p} outputs")
    return ct.ss(A, B, C, D, dt=parts["dt"], inputs=parts["inputs"], outputs=parts["outputs"],
                 states=parts["states"], name=parts["name"])


def _read_dataclass(grp, where: str):
    key = str(grp.attrs["class"])
    cls = _resolve_class(key)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    stored = set(grp.keys())
    unknown = stored - set(fields)
    if unknown:
        raise _Corrupt(f"{where} ({key}) has fields {sorted(unknown)} unknown to this version")
    init_kw, late = {}, {}
    for fname, f in fields.items():
        if fname not in stored:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise _Corrupt(f"{where} ({key}) lacks the required field {fname!r}")
            continue
        val = _read(grp[fname], f"{where}.{fname}")
        (init_kw if f.init else late)[fname] = val
    try:
        obj = cls(**init_kw)
    except (TypeError, ValueError) as exc:
        raise _Corrupt(f"{where} ({key}) cannot be re-created: {exc}") from None
    for fname, val in late.items():
        object.__setattr__(obj, fname, val)
    return obj


# --------------------------------------------------------------------------- digest


def _canon_attr(value) -> bytes:
    if isinstance(value, str):
        return b"s" + value.encode()
    if isinstance(value, bytes):
        return b"b" + value
    arr = np.asarray(value)
    if arr.dtype.kind == "O":
        return b"o" + json.dumps([str(x) for x in arr.ravel()]).encode()
    return f"{arr.dtype.str}{arr.shape}".encode() + arr.tobytes()


def _digest(f: h5py.File) -> str:
    """SHA-256 over every node name, attribute and data value (sorted, deterministic)."""
    h = hashlib.sha256()

    def visit(node, path):
        h.update(b"\0node:" + path.encode())
        for k in sorted(node.attrs.keys()):
            if path == "/" and k == "sha256":
                continue
            h.update(b"\0attr:" + k.encode() + b"=" + _canon_attr(node.attrs[k]))
        if isinstance(node, h5py.Dataset):
            if node.shape is None:
                h.update(b"\0empty:" + node.dtype.str.encode())
            elif h5py.check_string_dtype(node.dtype) is not None:
                val = node.asstr()[()]
                vals = [val] if isinstance(val, str) else [str(x) for x in np.ravel(val)]
                h.update(b"\0str" + str(node.shape).encode() + json.dumps(vals).encode())
            else:
                arr = np.ascontiguousarray(node[()])
                h.update(f"\0{arr.dtype.str}{arr.shape}".encode() + arr.tobytes())
        else:
            for k in sorted(node.keys()):
                visit(node[k], f"{path.rstrip('/')}/{k}")

    visit(f, "/")
    return h.hexdigest()


# --------------------------------------------------------------------------- FRFs


def paper_frf(
    controller: ct.StateSpace,
    actuator: ProofMassActuator,
    structure: SDOFStructure | None = None,
    errors=((0.0, 0.0), (0.5, -0.5)),
    frequency_hz=None,
) -> PaperFRF:
    """Frequency responses of the paper's Fig. 6 for one controller (Section 4).

    For each actuator error case (ErK, ErC) the actual actuator of eq (10) is
    ``actuator.with_errors(ErK, ErC)`` mounted on ``structure`` without the
    virtual structure (Fig. 2(a), Fig. 5), and the loop is closed with
    u = K a_1 (Section 2.2: the structure's acceleration replaces the virtual
    structure's, eq (4)).

    Parameters
    ----------
    controller : control.StateSpace
        SISO controller, input acceleration (m/s^2), output force (N).
    actuator : ProofMassActuator
        Nominal actuator (Table 1).
    structure : SDOFStructure, optional
        Controlled object; default :meth:`SDOFStructure.paper` (Section 4.1).
    errors : sequence of (float, float)
        (ErK, ErC) fractions; default the paper's (0, 0) and (+0.5, -0.5).
    frequency_hz : array_like, optional
        Frequencies in Hz (> 0); default 2001 log-spaced points 10 Hz - 10 kHz.

    Returns
    -------
    PaperFRF
    """
    from .lft import freqresp

    structure = SDOFStructure.paper() if structure is None else structure
    if frequency_hz is None:
        frequency_hz = np.logspace(1.0, 4.0, 2001)
    freq = np.asarray(frequency_hz, dtype=float).ravel()
    if freq.size == 0 or not np.all(np.isfinite(freq)) or np.any(freq <= 0):
        raise ValueError("frequency_hz must be a non-empty array of finite values > 0 Hz")
    errs = np.asarray(errors, dtype=float).reshape(-1, 2)
    omega = 2 * math.pi * freq
    ol = np.empty((errs.shape[0], freq.size), dtype=complex)
    cl = np.empty_like(ol)
    stable = np.empty(errs.shape[0], dtype=bool)
    for i, (erk, erc) in enumerate(errs):
        act = actuator.with_errors(float(erk), float(erc))
        sys_ol, sys_cl = _actual_loops(structure, act, controller)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", category=_linalg_warning())
            ol[i] = freqresp(sys_ol, omega)[:, 0, 0]
            cl[i] = freqresp(sys_cl, omega)[:, 0, 0]
        stable[i] = _is_stable(sys_cl)
    return PaperFRF(freq, errs, ol, cl, stable, structure, actuator)


def _is_stable(sys_) -> bool:
    """All poles in the open left half-plane (same test as analysis.peak_reduction)."""
    A = np.asarray(sys_.A, dtype=float)
    if A.size == 0:
        return True
    poles = np.linalg.eigvals(A)
    return bool(poles.real.max() < -1e-12 * max(float(np.abs(poles).max()), 1.0))


def _linalg_warning():
    import scipy.linalg as sl

    return sl.LinAlgWarning


def _actual_loops(structure, actuator, controller):
    """(open loop, closed loop with u = K a_1), both f -> a_1; see :mod:`.analysis`."""
    from .analysis import closed_loop, open_loop

    return open_loop(structure, actuator), closed_loop(structure, actuator, controller)


# --------------------------------------------------------------------------- save


def _versions() -> dict[str, str]:
    from importlib import metadata

    out = {"hinf_casadi": _package_version(), "python": sys.version.split()[0],
           "platform": platform.platform()}
    for dep in _DEPENDENCIES:
        try:
            out[dep] = metadata.version(dep)
        except metadata.PackageNotFoundError:
            out[dep] = "not installed"
    out["hdf5"] = h5py.version.hdf5_version
    return out


def _package_version() -> str:
    from . import __version__

    return __version__


def _call_hook(stage: str, tmp: str) -> None:
    if _test_hook is not None:
        _test_hook(stage, tmp)


def _fsync_path(path: str, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        if directory:  # some platforms cannot open directories; the rename is still atomic
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


def _default_mode(target: str) -> int:
    try:
        return os.stat(target).st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def save_design(path, design: Design, *, robustness=None, frf=True, overwrite=False) -> str:
    """Save a design (and optionally its robustness report) to an HDF5 file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Target file (conventionally ``*.h5``). Its directory must exist.
    design : Design
        The design; its plant carries the actuator, virtual structure,
        uncertainty (eqs (1)-(14)) and weights Q, R (eq (18)).
    robustness : object, optional
        A robustness report (an allow-listed frozen dataclass such as
        ``RobustnessReport``), stored under ``/robustness``.
    frf : bool or PaperFRF
        ``True`` (default): compute and store the Fig. 6 frequency responses
        (:func:`paper_frf`) when the plant carries an actuator and the
        controller is SISO; ``False``: store none; a :class:`PaperFRF`:
        store that one.
    overwrite : bool
        Replace an existing file. Default False: an existing target is never
        touched.

    Returns
    -------
    str
        The absolute path written.

    Raises
    ------
    ArchiveExistsError
        ``path`` exists and ``overwrite`` is False.
    ArchiveError
        The directory does not exist or the file cannot be written.
    TypeError
        Something in the design is of a type the archive cannot store (the
        message names it); nothing is written.

    Notes
    -----
    The file is written to a temporary file in the same directory, flushed
    and fsync'ed, then renamed over the target. A writer killed at any point
    leaves the previous file intact (and possibly a stale hidden
    ``.<name>.*.tmp`` file, never a partial target).
    """
    if not isinstance(design, Design):
        raise TypeError(f"design must be a hinf_casadi.Design, got {type(design).__name__}")
    if robustness is not None and not (dataclasses.is_dataclass(robustness)
                                       and _allowed_key(type(robustness))):
        raise TypeError(
            f"robustness must be an allow-listed dataclass (e.g. RobustnessReport), got "
            f"{type(robustness).__name__}"
        )
    target = os.path.abspath(os.fspath(path))
    directory = os.path.dirname(target)
    if not os.path.isdir(directory):
        raise ArchiveError(errno.ENOENT, f"directory {directory!r} does not exist", target)
    if os.path.isdir(target):
        raise ArchiveError(errno.EISDIR, "target is a directory", target)
    if os.path.lexists(target) and not overwrite:
        raise ArchiveExistsError(
            errno.EEXIST, "file exists; pass overwrite=True to replace it", target
        )
    if frf is True:
        frf_data = _default_frf(design)
    elif frf is False or frf is None:
        frf_data = None
    elif isinstance(frf, PaperFRF):
        frf_data = frf
    else:
        raise TypeError(f"frf must be True, False or a PaperFRF, got {type(frf).__name__}")

    mode = _default_mode(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(target)}.", suffix=".tmp",
                               dir=directory)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["schema_version"] = np.int64(SCHEMA_VERSION)
            f.attrs["created_utc"] = _dt.datetime.now(_dt.timezone.utc).isoformat(
                timespec="seconds")
            versions = _versions()
            f.attrs["hinf_casadi_version"] = versions["hinf_casadi"]
            prov = f.create_group("provenance")
            _set_kind(prov, "provenance")
            for k, val in versions.items():
                prov.attrs[k] = val
            _write(f, "design", design, "design")
            _call_hook("partial", tmp)
            if robustness is not None:
                _write(f, "robustness", robustness, "robustness")
            if frf_data is not None:
                _write(f, "frf", frf_data, "frf")
            f.flush()
            f.attrs["sha256"] = _digest(f)
        os.chmod(tmp, mode)
        _fsync_path(tmp)
        _call_hook("written", tmp)
        if overwrite:
            os.replace(tmp, target)
        else:
            _link_no_clobber(tmp, target)
        _fsync_path(directory, directory=True)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return target


def _link_no_clobber(tmp: str, target: str) -> None:
    """Publish ``tmp`` as ``target`` atomically, failing if ``target`` appeared meanwhile."""
    try:
        os.link(tmp, target)
    except FileExistsError:
        raise ArchiveExistsError(
            errno.EEXIST, "file exists; pass overwrite=True to replace it", target
        ) from None
    except OSError:
        # Hard links unsupported (some network/FAT filesystems): check, then rename.
        if os.path.lexists(target):
            raise ArchiveExistsError(
                errno.EEXIST, "file exists; pass overwrite=True to replace it", target
            ) from None
        os.replace(tmp, target)
        return
    os.unlink(tmp)


def _default_frf(design: Design) -> PaperFRF | None:
    plant = design.plant
    K = design.controller
    if plant.actuator is None or K.ninputs != 1 or K.noutputs != 1:
        return None
    return paper_frf(K, plant.actuator)


# --------------------------------------------------------------------------- load


def load_archive(path) -> DesignArchive:
    """Read a design file written by :func:`save_design`, with everything it holds.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    DesignArchive

    Raises
    ------
    ArchiveError
        The file is missing, truncated, corrupted (checksum mismatch or
        undecodable content), foreign (an HDF5 or other file that is not a
        hinf_casadi design) or written by a newer schema. The message says
        which. No partial data is ever returned.
    """
    p = os.path.abspath(os.fspath(path))
    if not os.path.exists(p):
        raise ArchiveError(errno.ENOENT, "no such file", p)
    if os.path.isdir(p):
        raise ArchiveError(errno.EISDIR, "is a directory, not a design file", p)
    size = os.path.getsize(p)
    with open(p, "rb") as fh:
        head = fh.read(8)
    if size == 0:
        raise ArchiveError(f"{p}: truncated design file (0 bytes)")
    if head != _HDF5_SIGNATURE:
        if size < 8 and _HDF5_SIGNATURE.startswith(head):
            raise ArchiveError(f"{p}: truncated design file ({size} bytes)")
        raise ArchiveError(
            f"{p}: foreign or corrupted file: not an HDF5 file (no HDF5 signature), "
            "so not a hinf_casadi design"
        )
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        msg = str(exc)
        if "truncated" in msg.lower():
            raise ArchiveError(f"{p}: truncated design file ({size} bytes; {msg})") from None
        raise ArchiveError(f"{p}: corrupted design file (HDF5 cannot open it: {msg})") from None
    try:
        with f:
            return _load_open(f, p)
    except ArchiveError:
        raise
    except _Corrupt as exc:
        raise ArchiveError(f"{p}: corrupted design file ({exc})") from None
    except Exception as exc:  # any decoding failure means the content is damaged
        raise ArchiveError(
            f"{p}: corrupted design file ({type(exc).__name__}: {exc})"
        ) from None


def _load_open(f: h5py.File, p: str) -> DesignArchive:
    fmt = f.attrs.get("format")
    if isinstance(fmt, bytes):
        fmt = fmt.decode(errors="replace")
    if fmt != FORMAT:
        raise ArchiveError(
            f"{p}: foreign HDF5 file: format attribute is {fmt!r}, expected {FORMAT!r} "
            "(not written by hinf_casadi.save_design)"
        )
    ver = f.attrs.get("schema_version")
    if ver is None or np.asarray(ver).dtype.kind not in "iu" or np.asarray(ver).shape != ():
        raise _Corrupt(f"schema_version attribute is {ver!r}")
    ver = int(ver)
    if ver > SCHEMA_VERSION:
        raise ArchiveError(
            f"{p}: newer schema: the file has schema version {ver}, this hinf_casadi "
            f"{_package_version()} reads versions <= {SCHEMA_VERSION}; upgrade hinf_casadi"
        )
    if ver < 1:
        raise _Corrupt(f"schema version {ver} is invalid")
    stored = f.attrs.get("sha256")
    if stored is None:
        raise _Corrupt("the sha256 attribute is missing")
    actual = _digest(f)
    if str(stored) != actual:
        raise _Corrupt(f"checksum mismatch: stored sha256 {str(stored)[:16]}..., "
                       f"content {actual[:16]}...")
    design = _read(f["design"], "design")
    if not isinstance(design, Design):
        raise _Corrupt(f"/design holds a {type(design).__name__}, not a Design")
    robust = _read(f["robustness"], "robustness") if "robustness" in f else None
    frf = _read(f["frf"], "frf") if "frf" in f else None
    if frf is not None and not isinstance(frf, PaperFRF):
        raise _Corrupt(f"/frf holds a {type(frf).__name__}, not a PaperFRF")
    versions = {k: str(v) for k, v in f["provenance"].attrs.items() if k != "kind"}
    return DesignArchive(design, robust, frf, ver, str(f.attrs["created_utc"]), versions, p)


def load_design(path) -> Design:
    """Load the :class:`~hinf_casadi.Design` stored in a file by :func:`save_design`.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Design
        Equal, field by field, to the saved one (controller matrices and
        signal names, gamma including NaN/inf, poles, settings, plant).

    Raises
    ------
    ArchiveError
        Missing, truncated, corrupted, foreign or newer-schema file (see
        :func:`load_archive`).
    """
    return load_archive(path).design
