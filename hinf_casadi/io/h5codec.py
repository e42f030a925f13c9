"""The HDF5 codec of design archives: an explicit, allow-listed mapping of values (private).

``None``, bools, ints, floats (NaN and inf included), complex numbers, strings,
numpy arrays (numeric, boolean, complex or unicode), lists, tuples, dicts with
string keys, :class:`control.StateSpace`, :class:`control.FrequencyResponseData`
and the frozen dataclasses of an
allow-list (:data:`ALLOWED_DATACLASSES`, extendable by
:func:`register_dataclass`). Every node carries a ``kind`` attribute and
physical quantities a ``units`` attribute. Nothing is ever pickled and decoding
never imports a class outside the allow-list. Names renamed since schema 1 are
translated when reading (:data:`LEGACY_CLASSES`, :data:`LEGACY_FIELDS`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json

import control as ct
import h5py
import numpy as np

__all__ = ["ALLOWED_DATACLASSES", "LEGACY_CLASSES", "LEGACY_FIELDS", "Corrupt",
           "register_dataclass", "allowed_key", "write", "read", "digest", "set_kind"]


class Corrupt(Exception):
    """Structural problem found while decoding (reported as 'corrupted' by the archive)."""


#: Frozen dataclasses that may be stored and re-created, as "module:qualname".
#: A class listed here is imported lazily, only when a file refers to it, so an
#: entry for a module that is not installed is harmless. Adding a result type
#: to the archive is one line here (or a call to :func:`register_dataclass`).
ALLOWED_DATACLASSES: tuple[str, ...] = (
    "hinf_casadi.models:ProofMassActuator",
    "hinf_casadi.models:VirtualStructure",
    "hinf_casadi.structures.sdof:SDOFStructure",
    "hinf_casadi.structures.plate:PlateStructure",
    "hinf_casadi.structures._base:ModelStructure",
    "hinf_casadi.structures.measured:MeasuredStructure",
    "hinf_casadi.uncertainty:ActuatorUncertainty",
    "hinf_casadi.plant:GeneralizedPlant",
    "hinf_casadi.scaling:PlantScaling",
    "hinf_casadi.design:Design",
    "hinf_casadi.sampling:Butterworth",
    "hinf_casadi.sampling:Sampled",
    "hinf_casadi.paper.fig6:PaperFRF",
    "hinf_casadi.analysis.results:Resonance",
    "hinf_casadi.analysis.results:PeakReduction",
    "hinf_casadi.analysis.measured:FRDPeakReduction",
    "hinf_casadi.analysis.measured:FRDNyquist",
    "hinf_casadi.robust.report:RobustnessReport",
    "hinf_casadi.robust.passivity:PassivityReport",
    "hinf_casadi.robust.sampled:SampledPassivityReport",
    "hinf_casadi.robust.measured:FRDRobustnessReport",
    "hinf_casadi.synthesis.requirements:RequirementResult",
    "hinf_casadi.dsp.implementation:Implementation",
    "hinf_casadi.dsp.implementation:QuantizationReport",
    "hinf_casadi.dsp.implementation:BoxSimulation",
    "hinf_casadi.dsp.implementation:FsSweep",
)

#: Classes stored under another name by earlier schema versions (read-only translation).
LEGACY_CLASSES: dict[str, str] = {
    "hinf_casadi.archive:PaperFRF": "hinf_casadi.paper.fig6:PaperFRF",
    "hinf_casadi.analysis:PaperFRF": "hinf_casadi.paper.fig6:PaperFRF",
    "hinf_casadi.analysis:Resonance": "hinf_casadi.analysis.results:Resonance",
    "hinf_casadi.models:SDOFStructure": "hinf_casadi.structures.sdof:SDOFStructure",
    "hinf_casadi.dsp.filters:Butterworth": "hinf_casadi.sampling:Butterworth",
    "hinf_casadi.robustness:RobustnessReport": "hinf_casadi.robust.report:RobustnessReport",
}
#: Fields renamed since schema version 1: {class key: {old name: new name}}.
LEGACY_FIELDS: dict[str, dict[str, str]] = {
    "hinf_casadi.design:Design": {"gamma_bound": "gamma_claimed"},
    "hinf_casadi.robust.report:RobustnessReport": {
        "critical_frequency": "critical_frequency_hz", "peak_frequency": "peak_frequency_hz",
        "closed_loop_peak_frequency": "closed_loop_peak_frequency_hz",
        "worst_frequency": "worst_frequency_hz"},
}

# Units of dataclass fields, keyed by "module:qualname". A field's own
# ``metadata={"units": ...}`` takes precedence over this table.
_UNITS: dict[str, dict[str, str]] = {
    "hinf_casadi.models:ProofMassActuator": {
        "mass": "kg", "stiffness": "N/m", "damping": "N s/m"},
    "hinf_casadi.models:VirtualStructure": {
        "mass": "kg", "stiffness": "N/m", "damping": "N s/m"},
    "hinf_casadi.structures.sdof:SDOFStructure": {
        "mass": "kg", "stiffness": "N/m", "damping": "N s/m"},
    "hinf_casadi.structures.plate:PlateStructure": {
        "width": "m", "length": "m", "thickness": "m", "youngs_modulus": "Pa",
        "density": "kg/m^3", "actuator_point": "m", "fixed_mass": "kg",
        "clamp_translational_stiffness": "N/m per m", "clamp_rotational_stiffness":
        "N m/rad per m", "damping_ratio": "1"},
    "hinf_casadi.structures._base:ModelStructure": {
        "system": "input force in N, output acceleration in m/s^2"},
    "hinf_casadi.structures.measured:MeasuredStructure": {
        "frd": "(m/s^2)/N at omega in rad/s", "phase_error_deg": "deg"},
    "hinf_casadi.uncertainty:ActuatorUncertainty": {"stiffness": "N/m", "damping": "N s/m"},
    "hinf_casadi.plant:GeneralizedPlant": {
        "Q": "s^2/m", "R": "1/N", "system": "SI (inputs N, outputs m/s^2 or weighted)"},
    "hinf_casadi.scaling:PlantScaling": {"time_scale": "rad/s", "u_scale": "N per scaled unit",
                                         "y_scale": "m/s^2 per scaled unit", "state_scale": "1"},
    "hinf_casadi.design:Design": {
        "controller": "input y' in m/s^2, output u in N",
        "gamma": "1 (closed-loop gain of the weighted channels)",
        "gamma_claimed": "1 (closed-loop gain of the weighted channels)",
        "peak_frequency_hz": "Hz", "closed_loop_poles": "rad/s", "wall_time": "s"},
    "hinf_casadi.paper.fig6:PaperFRF": {
        "frequency_hz": "Hz", "errors": "1 (fractions of nominal k_0, c_0)",
        "open_loop": "(m/s^2)/N", "closed_loop": "(m/s^2)/N"},
    "hinf_casadi.robust.passivity:PassivityReport": {
        "margin": "1 (normalized Delta, box = 1)", "critical_frequency_hz": "Hz",
        "critical_point": "1 (normalized Delta_k, Delta_c)", "frequency_hz": "Hz",
        "nominal_added_damping": "N s/m", "worst_added_damping": "N s/m",
        "worst_point": "1 (normalized Delta_k, Delta_c)", "box_limit": "1", "timings": "s",
        "controller": "input a in m/s^2, output u in N"},
    "hinf_casadi.analysis.results:Resonance": {
        "frequency_hz": "Hz", "open_loop_gain": "(m/s^2)/N", "closed_loop_gain": "(m/s^2)/N",
        "reduction_db": "dB"},
    "hinf_casadi.robust.report:RobustnessReport": {
        "margin": "1 (normalized Delta, box = 1)", "critical_frequency_hz": "Hz",
        "critical_point": "1 (normalized Delta_k, Delta_c)", "delta_k": "1 (normalized)",
        "delta_c": "1 (normalized)", "max_real_part": "rad/s", "min_damping": "1",
        "reduction_db": "dB", "peak_frequency_hz": "Hz", "worst_reduction_db": "dB",
        "closed_loop_peak_frequency_hz": "Hz", "peak_ratio_db": "dB",
        "worst_point": "1 (normalized Delta_k, Delta_c)", "worst_frequency_hz": "Hz",
        "nominal_reduction_db": "dB", "box": "1 (normalized)", "band": "Hz", "timings": "s"},
}

_UNITS.update({
    "hinf_casadi.sampling:Butterworth": {"cutoff_hz": "Hz", "cutoff_fraction": "1 (of fs)"},
    "hinf_casadi.sampling:Sampled": {"fs": "Hz", "delay_samples": "samples",
                                     "prewarp_hz": "Hz"},
    "hinf_casadi.robust.measured:FRDRobustnessReport": {
        "margin": "1 (normalized Delta, box = 1)", "margin_data": "1 (normalized Delta)",
        "coverage_margin": "1 (normalized Delta)", "critical_frequency_hz": "Hz",
        "critical_point": "1 (normalized Delta_k, Delta_c)", "frequency_range_hz": "Hz",
        "frequency_hz": "Hz", "alpha_per_frequency": "1 (normalized Delta)",
        "delta_k": "1 (normalized)", "delta_c": "1 (normalized)", "reduction_db": "dB",
        "peak_frequency_hz": "Hz", "peak_ratio_db": "dB", "closed_loop_peak_frequency_hz": "Hz",
        "worst_reduction_db": "dB", "worst_frequency_hz": "Hz", "nominal_reduction_db": "dB",
        "band": "Hz", "timings": "s"},
    "hinf_casadi.dsp.implementation:QuantizationReport": {
        "sos": "scipy SOS rows [b0 b1 b2 a0 a1 a2]", "margin": "1 (normalized Delta)",
        "reduction_db": "dB", "frf_error": "1 (relative)"},
    "hinf_casadi.dsp.implementation:BoxSimulation": {
        "points": "1 (normalized Delta_k, Delta_c)", "growth_per_s": "1/s",
        "spectral_radius": "1"},
    "hinf_casadi.dsp.implementation:FsSweep": {
        "fs": "Hz", "margin": "1 (normalized Delta)", "margin_estimate": "1 (normalized Delta)",
        "reduction_db": "dB", "lowest_fs_hz": "Hz"},
    "hinf_casadi.dsp.implementation:Implementation": {
        "controller": "discrete, input y in m/s^2, output u in N, dt = 1/fs in s",
        "sos": "scipy SOS rows [b0 b1 b2 a0 a1 a2]", "fs": "Hz", "prewarp_hz": "Hz",
        "delay_samples": "samples", "continuous_controller": "input y in m/s^2, output u in N",
        "original_controller": "input y in m/s^2, output u in N", "fast_poles": "rad/s",
        "margin": "1 (normalized Delta, box = 1)", "critical_point": "1 (normalized Delta)",
        "critical_frequency_hz": "Hz", "margin_continuous": "1 (normalized Delta)",
        "margin_fast_modes": "1 (normalized Delta)", "margin_estimate": "1 (normalized Delta)",
        "estimate_frequency_hz": "Hz", "band": "Hz", "peak_frequency_hz": "Hz",
        "reduction_db": "dB", "reduction_continuous_db": "dB", "reduction_fast_modes_db": "dB",
        "peak_to_peak_db": "dB", "peak_to_peak_continuous_db": "dB", "timings": "s"},
})

_REGISTERED: dict[str, type] = {}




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


def allowed_key(cls: type) -> str | None:
    key = _class_key(cls)
    if key in _REGISTERED or key in ALLOWED_DATACLASSES:
        return key
    return None


def _resolve_class(key: str) -> type:
    """The class for an allow-listed key (lazy import); Corrupt otherwise."""
    if key in _REGISTERED:
        return _REGISTERED[key]
    if key not in ALLOWED_DATACLASSES:
        raise Corrupt(f"class {key!r} is not in the archive allow-list")
    mod, _, qual = key.partition(":")
    try:
        obj = importlib.import_module(mod)
        for part in qual.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise Corrupt(f"class {key!r} cannot be imported in this installation ({exc})") from None
    return obj


# --------------------------------------------------------------------------- encoding


def set_kind(node, kind: str, units: str | None = None) -> None:
    node.attrs["kind"] = kind
    if units:
        node.attrs["units"] = units


def write(parent: h5py.Group, name: str, value, where: str, units: str | None = None) -> None:
    """Store ``value`` as child ``name`` of ``parent`` (``where`` names it in errors)."""
    if value is None:
        ds = parent.create_dataset(name, data=h5py.Empty("f8"))
        set_kind(ds, "none")
    elif isinstance(value, (bool, np.bool_)):
        ds = parent.create_dataset(name, data=np.bool_(value))
        set_kind(ds, "bool", units)
    elif isinstance(value, (int, np.integer)):
        iv = int(value)
        if not -(2**63) <= iv < 2**63:
            raise ValueError(f"{where} = {iv} does not fit in a 64-bit integer")
        ds = parent.create_dataset(name, data=np.int64(iv))
        set_kind(ds, "int", units)
    elif isinstance(value, (float, np.floating)):
        ds = parent.create_dataset(name, data=np.float64(value))
        set_kind(ds, "float", units)
    elif isinstance(value, (complex, np.complexfloating)):
        ds = parent.create_dataset(name, data=np.complex128(value))
        set_kind(ds, "complex", units)
    elif isinstance(value, str):
        ds = parent.create_dataset(name, data=value, dtype=h5py.string_dtype("utf-8"))
        set_kind(ds, "str", units)
    elif isinstance(value, np.ndarray):
        _write_array(parent, name, value, where, units)
    elif isinstance(value, (list, tuple)):
        grp = parent.create_group(name)
        set_kind(grp, "list" if isinstance(value, list) else "tuple", units)
        grp.attrs["length"] = len(value)
        for i, item in enumerate(value):
            write(grp, str(i), item, f"{where}[{i}]")
    elif isinstance(value, dict):
        grp = parent.create_group(name)
        set_kind(grp, "dict", units)
        grp.attrs["length"] = len(value)
        for i, (key, item) in enumerate(value.items()):
            if not isinstance(key, str):
                raise TypeError(
                    f"{where} has a key {key!r} of type {type(key).__name__}; "
                    "only string keys can be archived"
                )
            write(grp, str(i), item, f"{where}[{key!r}]")
            grp[str(i)].attrs["key"] = key
    elif isinstance(value, ct.StateSpace):
        _write_statespace(parent, name, value, where, units)
    elif isinstance(value, ct.FrequencyResponseData):
        _write_frd(parent, name, value, where, units)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        _write_dataclass(parent, name, value, where, units)
    else:
        raise TypeError(
            f"{where} has type {type(value).__module__}.{type(value).__qualname__}, which the "
            "archive cannot store (allowed: None, bool, int, float, complex, str, numpy arrays, "
            "lists, tuples, dicts with str keys, control.StateSpace, "
            "control.FrequencyResponseData and allow-listed frozen dataclasses; "
            "see hinf_casadi.io.register_dataclass)"
        )


def _write_array(parent, name, arr: np.ndarray, where: str, units) -> None:
    kind = arr.dtype.kind
    if kind in "biufc":
        ds = parent.create_dataset(name, data=arr)
        set_kind(ds, "ndarray", units)
    elif kind == "U":
        ds = parent.create_dataset(name, data=arr.astype(object), dtype=h5py.string_dtype("utf-8"))
        set_kind(ds, "ndarray_str", units)
    else:
        raise TypeError(
            f"{where} is a numpy array of dtype {arr.dtype}; allowed: bool, integer, float, "
            "complex or unicode string arrays"
        )
    ds.attrs["dtype"] = arr.dtype.str


def _write_statespace(parent, name, sys_: ct.StateSpace, where: str, units) -> None:
    grp = parent.create_group(name)
    set_kind(grp, "statespace", units)
    n, m, p = sys_.nstates, sys_.ninputs, sys_.noutputs
    mats = {
        "A": np.asarray(sys_.A, dtype=float).reshape(n, n),
        "B": np.asarray(sys_.B, dtype=float).reshape(n, m),
        "C": np.asarray(sys_.C, dtype=float).reshape(p, n),
        "D": np.asarray(sys_.D, dtype=float).reshape(p, m),
    }
    for key, M in mats.items():
        write(grp, key, M, f"{where}.{key}")
    write(grp, "inputs", list(sys_.input_labels), f"{where}.inputs")
    write(grp, "outputs", list(sys_.output_labels), f"{where}.outputs")
    write(grp, "states", list(sys_.state_labels), f"{where}.states")
    write(grp, "name", str(sys_.name), f"{where}.name")
    dt = sys_.dt
    write(grp, "dt", dt if dt is None or isinstance(dt, bool) else float(dt), f"{where}.dt")


def _write_frd(parent, name, frd: ct.FrequencyResponseData, where: str, units) -> None:
    grp = parent.create_group(name)
    set_kind(grp, "frd", units)
    write(grp, "omega", np.asarray(frd.omega, dtype=float), f"{where}.omega", "rad/s")
    write(grp, "response", np.asarray(frd.frdata, dtype=complex), f"{where}.response")
    write(grp, "inputs", list(frd.input_labels), f"{where}.inputs")
    write(grp, "outputs", list(frd.output_labels), f"{where}.outputs")
    write(grp, "name", str(frd.name), f"{where}.name")


def _write_dataclass(parent, name, obj, where: str, units) -> None:
    cls = type(obj)
    key = allowed_key(cls)
    if key is None:
        raise TypeError(
            f"{where} is a {cls.__module__}.{cls.__qualname__} dataclass, which is not in the "
            "archive allow-list (hinf_casadi.io.h5codec.ALLOWED_DATACLASSES; add it with "
            "hinf_casadi.register_dataclass)"
        )
    grp = parent.create_group(name)
    set_kind(grp, "dataclass", units)
    grp.attrs["class"] = key
    table = _UNITS.get(key, {})
    for f in dataclasses.fields(obj):
        unit = f.metadata.get("units", table.get(f.name)) if f.metadata else table.get(f.name)
        write(grp, f.name, getattr(obj, f.name), f"{where}.{f.name}", unit)


# --------------------------------------------------------------------------- decoding


def read(node, where: str):
    """Inverse of :func:`write`; raises Corrupt on anything unexpected."""
    kind = node.attrs.get("kind")
    if isinstance(kind, bytes):
        kind = kind.decode()
    if kind is None:
        raise Corrupt(f"{where} has no 'kind' attribute")
    is_ds = isinstance(node, h5py.Dataset)
    scalar_kinds = {"none", "bool", "int", "float", "complex", "str", "ndarray", "ndarray_str"}
    if (kind in scalar_kinds) != is_ds:
        raise Corrupt(f"{where}: node type does not match kind {kind!r}")
    if kind == "none":
        return None
    if kind in ("bool", "int", "float", "complex", "str"):
        if node.shape != ():
            raise Corrupt(f"{where}: a {kind} must be a scalar dataset, found shape {node.shape}")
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
            raise Corrupt(f"{where}: expected {n} items")
        items = [read(node[str(i)], f"{where}[{i}]") for i in range(n)]
        return items if kind == "list" else tuple(items)
    if kind == "dict":
        n = int(node.attrs["length"])
        if set(node.keys()) != {str(i) for i in range(n)}:
            raise Corrupt(f"{where}: expected {n} entries")
        out = {}
        for i in range(n):
            child = node[str(i)]
            key = str(child.attrs["key"])
            out[key] = read(child, f"{where}[{key!r}]")
        return out
    if kind == "statespace":
        return _read_statespace(node, where)
    if kind == "frd":
        return _read_frd(node, where)
    if kind == "dataclass":
        return _read_dataclass(node, where)
    raise Corrupt(f"{where} has unknown kind {kind!r}")


def _read_statespace(grp, where: str) -> ct.StateSpace:
    parts = {k: read(grp[k], f"{where}.{k}") for k in
             ("A", "B", "C", "D", "inputs", "outputs", "states", "name", "dt")}
    A, B, C, D = (np.asarray(parts[k], dtype=float) for k in "ABCD")
    n, m, p = len(parts["states"]), len(parts["inputs"]), len(parts["outputs"])
    if A.shape != (n, n) or B.shape != (n, m) or C.shape != (p, n) or D.shape != (p, m):
        raise Corrupt(f"{where}: matrix shapes {A.shape}, {B.shape}, {C.shape}, {D.shape} do "
                       f"not match {n} states, {m} inputs, {p} outputs")
    return ct.ss(A, B, C, D, dt=parts["dt"], inputs=parts["inputs"], outputs=parts["outputs"],
                 states=parts["states"], name=parts["name"])


def _read_frd(grp, where: str) -> ct.FrequencyResponseData:
    parts = {k: read(grp[k], f"{where}.{k}") for k in
             ("omega", "response", "inputs", "outputs", "name")}
    w = np.asarray(parts["omega"], dtype=float)
    data = np.asarray(parts["response"], dtype=complex)
    if data.ndim != 3 or data.shape != (len(parts["outputs"]), len(parts["inputs"]), w.size):
        raise Corrupt(f"{where}: response shape {data.shape} does not match "
                      f"{len(parts['outputs'])} outputs, {len(parts['inputs'])} inputs and "
                      f"{w.size} frequencies")
    return ct.frd(data, w, inputs=parts["inputs"], outputs=parts["outputs"], name=parts["name"])


def _read_dataclass(grp, where: str):
    key = str(grp.attrs["class"])
    key = LEGACY_CLASSES.get(key, key)
    cls = _resolve_class(key)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    renamed = LEGACY_FIELDS.get(key, {})
    names = {renamed.get(k, k): k for k in grp.keys()}   # current name -> stored name
    stored = set(names)
    unknown = stored - set(fields)
    if unknown:
        raise Corrupt(f"{where} ({key}) has fields {sorted(unknown)} unknown to this version")
    init_kw, late = {}, {}
    for fname, f in fields.items():
        if fname not in stored:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise Corrupt(f"{where} ({key}) lacks the required field {fname!r}")
            continue
        val = read(grp[names[fname]], f"{where}.{fname}")
        (init_kw if f.init else late)[fname] = val
    try:
        obj = cls(**init_kw)
    except (TypeError, ValueError) as exc:
        raise Corrupt(f"{where} ({key}) cannot be re-created: {exc}") from None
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


def digest(f: h5py.File) -> str:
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
