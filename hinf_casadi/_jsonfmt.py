"""Strict JSON: what the commands print with ``--json`` and the DSP export writes.

Standard JSON has no NaN or infinity, so non-finite floats are written as
the strings ``"nan"``, ``"inf"`` and ``"-inf"``; complex numbers become
``{"re": ..., "im": ...}``; state-space models their matrices, sample time
``dt`` (s; 0 for continuous time) and signal names; dataclasses (designs,
reports, models) a dict of their fields.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

__all__ = ["dumps", "to_json"]


def _number(x: float):
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def to_json(obj, *, arrays: bool = True):
    """Convert a result into values that :func:`json.dumps` writes as strict JSON.

    Parameters
    ----------
    obj : object
        Numbers, strings, containers, numpy arrays, ``control.StateSpace``
        models or dataclass instances, nested in any way.
    arrays : bool
        When False, numpy arrays that are dataclass fields are left out (the
        grid maps of a robustness report, for a short summary).

    Returns
    -------
    object
        Made of ``dict``, ``list``, ``str``, ``int``, ``float`` (finite),
        ``bool`` and ``None`` only; other objects become their ``str``.
    """
    import control as ct

    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _number(float(obj))
    if isinstance(obj, (complex, np.complexfloating)):
        return {"re": _number(float(obj.real)), "im": _number(float(obj.imag))}
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind == "c":
            return {"re": to_json(obj.real), "im": to_json(obj.imag)}
        return to_json(obj.tolist()) if obj.ndim else to_json(obj.item())
    if isinstance(obj, dict):
        return {str(k): to_json(v, arrays=arrays) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json(v, arrays=arrays) for v in obj]
    if isinstance(obj, ct.StateSpace):
        out = {name: to_json(np.asarray(getattr(obj, name))) for name in "ABCD"}
        out.update(dt=_number(float(obj.dt if obj.dt not in (None, True) else 0.0)),
                   inputs=list(obj.input_labels), outputs=list(obj.output_labels),
                   states=list(obj.state_labels))
        return out
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_json(getattr(obj, f.name), arrays=arrays)
                for f in dataclasses.fields(obj)
                if arrays or not isinstance(getattr(obj, f.name), np.ndarray)}
    return str(obj)


def dumps(obj, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj`` (see :func:`to_json`); never writes NaN or Infinity.

    Parameters
    ----------
    obj : object
        Anything :func:`to_json` accepts.
    indent : int or None
        Indentation passed to :func:`json.dumps`.

    Returns
    -------
    str
    """
    return json.dumps(to_json(obj), indent=indent, allow_nan=False)
