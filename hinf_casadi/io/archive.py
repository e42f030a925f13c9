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
    /frf                  optional, :class:`~hinf_casadi.paper.PaperFRF`
    /implementation/<i>   optional, :class:`~hinf_casadi.dsp.Implementation` (one per DSP)

The mapping of values is explicit and allow-listed (:mod:`.h5codec`): nothing
is ever pickled and loading never imports a class outside the allow-list.
Schema 2 renamed a few fields and classes (``Design.gamma_bound`` is
``gamma_claimed``, report frequencies end in ``_hz``); schema-1 files are
read with those names translated.

Saves are atomic (:mod:`.atomic`): the file is written to a temporary file in
the target's directory, flushed, fsync'ed and renamed over the target, so a
writer killed at any moment leaves either the old file or the new one, never a
partial target.
A SHA-256 digest of the whole content, stored in the file, lets
:func:`load_design` tell a corrupted file from a valid one.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import errno
import os
import platform
import sys
from dataclasses import dataclass, field

import h5py
import numpy as np

from .. import _atomic as atomic
from .._version import __version__
from ..design import Design
from ..dsp import Implementation
from ..exceptions import ArchiveError
from ..paper import PaperFRF, paper_frf
from .h5codec import Corrupt, allowed_key, digest, read, set_kind, write

__all__ = [
    "SCHEMA_VERSION",
    "FORMAT",
    "ArchiveExistsError",
    "DesignArchive",
    "save_design",
    "load_design",
    "load_archive",
]

#: Version of the file layout written by :func:`save_design`. Readers accept
#: files with a version <= theirs and reject newer ones with an ArchiveError.
SCHEMA_VERSION = 2

#: Value of the root ``format`` attribute that marks a file as ours.
FORMAT = "hinf_casadi.design"

_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"

_DEPENDENCIES = ("numpy", "scipy", "control", "slycot", "casadi", "cvxpy", "clarabel",
                 "h5py", "matplotlib")


class ArchiveExistsError(ArchiveError, FileExistsError):
    """The target file exists and ``overwrite`` is False (an ArchiveError and a FileExistsError)."""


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
    implementations : tuple of Implementation
        The stored DSP implementations of the design (``hinf_casadi.implement``), if any.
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
    implementations: tuple = ()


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
    return __version__


def save_design(path, design: Design, *, robustness=None, frf=True, implementation=None,
                overwrite=False) -> str:
    """Save a design (and optionally its robustness report) to an HDF5 file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Target file (conventionally ``*.h5``). Its directory must exist.
    design : Design
        The design; its plant carries the actuator, virtual structure,
        uncertainty (eqs (1)-(14)) and weights Q, R (eq (18)).
    robustness : object, optional
        A report of the design (any allow-listed result: RobustnessReport, the
        data-based FRDRobustnessReport of a measured FRF, PassivityReport, ...),
        stored under ``/robustness``.
    frf : bool or PaperFRF
        ``True`` (default): compute and store the Fig. 6 frequency responses
        (:func:`paper_frf`) when the plant carries an actuator and the
        controller is SISO; ``False``: store none; a :class:`PaperFRF`:
        store that one.
    implementation : Implementation or sequence of Implementation, optional
        DSP implementations of this design (:func:`hinf_casadi.implement`), stored
        under ``/implementation/0``, ``/implementation/1``, ...
    overwrite : bool
        Replace an existing file. Default False: an existing target is never
        touched.

    Returns
    -------
    str
        Absolute path of the archive.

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
                                       and allowed_key(type(robustness))):
        raise TypeError(
            f"robustness is a {type(robustness).__name__}; allowed: a report the archive "
            "stores (RobustnessReport, FRDRobustnessReport, PassivityReport, "
            "SampledPassivityReport, ... : hinf_casadi.io.h5codec.ALLOWED_DATACLASSES, or a "
            "class added by hinf_casadi.io.register_dataclass)"
        )
    impls = () if implementation is None else (
        (implementation,) if isinstance(implementation, Implementation) else tuple(implementation))
    for im in impls:
        if not isinstance(im, Implementation):
            raise TypeError(f"implementation must be an Implementation or a sequence of them, "
                            f"got {type(im).__name__}")
    target = atomic.check_target(path, overwrite, ArchiveError, ArchiveExistsError)
    if frf is True:
        frf_data = _default_frf(design)
    elif frf is False or frf is None:
        frf_data = None
    elif isinstance(frf, PaperFRF):
        frf_data = frf
    else:
        raise TypeError(f"frf must be True, False or a PaperFRF, got {type(frf).__name__}")

    def write_file(tmp):
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["schema_version"] = np.int64(SCHEMA_VERSION)
            f.attrs["created_utc"] = _dt.datetime.now(_dt.timezone.utc).isoformat(
                timespec="seconds")
            versions = _versions()
            f.attrs["hinf_casadi_version"] = versions["hinf_casadi"]
            prov = f.create_group("provenance")
            set_kind(prov, "provenance")
            for k, val in versions.items():
                prov.attrs[k] = val
            write(f, "design", design, "design")
            atomic.call_hook("partial", tmp)
            if robustness is not None:
                write(f, "robustness", robustness, "robustness")
            if frf_data is not None:
                write(f, "frf", frf_data, "frf")
            if impls:
                write(f, "implementation", list(impls), "implementation")
            f.flush()
            f.attrs["sha256"] = digest(f)

    return atomic.atomic_write(target, write_file, overwrite=overwrite, error=ArchiveError,
                               exists_error=ArchiveExistsError)


def _default_frf(design: Design) -> PaperFRF | None:
    plant = design.plant
    K = design.controller
    if plant.actuator is None or K.ninputs != 1 or K.noutputs != 1:
        return None
    return paper_frf(K, actuator=plant.actuator)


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
    except Corrupt as exc:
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
        raise Corrupt(f"schema_version attribute is {ver!r}")
    ver = int(ver)
    if ver > SCHEMA_VERSION:
        raise ArchiveError(
            f"{p}: newer schema: the file has schema version {ver}, this hinf_casadi "
            f"{_package_version()} reads versions <= {SCHEMA_VERSION}; upgrade hinf_casadi"
        )
    if ver < 1:
        raise Corrupt(f"schema version {ver} is invalid")
    stored = f.attrs.get("sha256")
    if stored is None:
        raise Corrupt("the sha256 attribute is missing")
    actual = digest(f)
    if str(stored) != actual:
        raise Corrupt(f"checksum mismatch: stored sha256 {str(stored)[:16]}..., "
                       f"content {actual[:16]}...")
    design = read(f["design"], "design")
    if not isinstance(design, Design):
        raise Corrupt(f"/design holds a {type(design).__name__}, not a Design")
    robust = read(f["robustness"], "robustness") if "robustness" in f else None
    frf = read(f["frf"], "frf") if "frf" in f else None
    if frf is not None and not isinstance(frf, PaperFRF):
        raise Corrupt(f"/frf holds a {type(frf).__name__}, not a PaperFRF")
    impls = tuple(read(f["implementation"], "implementation")) if "implementation" in f else ()
    if any(not isinstance(im, Implementation) for im in impls):
        raise Corrupt("/implementation holds something other than Implementations")
    versions = {k: str(v) for k, v in f["provenance"].attrs.items() if k != "kind"}
    return DesignArchive(design, robust, frf, ver, str(f.attrs["created_utc"]), versions, p,
                         impls)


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
