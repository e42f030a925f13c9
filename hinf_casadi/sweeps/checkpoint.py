"""Crash-safe streaming checkpoint of a sweep: a folder of atomically published part files.

Layout of ``CKPT/`` (created on first use)::

    manifest.json          the sweep's fingerprint, description, format and columns
    part-<point>-<id>.parquet   rows finished together, one file per append
    rows.parquet           all rows in product order, once the sweep is complete
    .lock                  held while a sweep writes (a second writer is refused)

(``.h5`` instead of ``.parquet`` when pyarrow is not installed.) Every file is
published by :func:`hinf_casadi.io.atomic.atomic_write` (temporary file in the
folder, fsync, rename): a sweep killed at any moment leaves complete part files
and at most a hidden ``.*.tmp`` file, never a half-written row, so a restart
sees exactly the rows that had finished. Rows are appended as soon as they
finish (one part per batch of rows that finished together). Many parts are
merged now and then into one (the merged file is published before the parts
are removed; a row found twice is the same row). Parquet folders read
directly with ``pandas.read_parquet(CKPT)`` (after completion, the one file).

Floats are stored as float64 and read back bit for bit.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import uuid
import warnings

from .._atomic import atomic_write
from ..exceptions import ArchiveError, HinfCasadiWarning, ParameterError

__all__ = ["Checkpoint", "read_rows", "default_format"]

FORMAT_VERSION = 1
MANIFEST = "manifest.json"
#: parts merged once there are this many
MERGE_AT = 256
_EXT = {"parquet": ".parquet", "hdf5": ".h5"}


def default_format() -> str:
    """``"parquet"`` when pyarrow is installed, else ``"hdf5"`` (h5py is a dependency)."""
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return "hdf5"
    return "parquet"


# --------------------------------------------------------------------------- file formats


def _arrow_type(t):
    import pyarrow as pa

    return {"int": pa.int64(), "float": pa.float64(), "str": pa.string(),
            "bool": pa.bool_()}[t]


def _write_parquet(path: str, rows: list, columns: list) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    schema = pa.schema([(c, _arrow_type(t)) for c, t in columns])
    data = {c: [r.get(c) for r in rows] for c, _ in columns}
    pq.write_table(pa.Table.from_pydict(data, schema=schema), path)


def _read_parquet(path: str) -> list:
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


def _write_hdf5(path: str, rows: list, columns: list) -> None:
    import h5py
    import numpy as np

    with h5py.File(path, "w") as f:
        f.attrs["columns"] = json.dumps(columns)
        for c, t in columns:
            vals = [r.get(c) for r in rows]
            null = np.array([x is None for x in vals], dtype=bool)
            if t == "float":
                data = np.array([math.nan if x is None else float(x) for x in vals],
                                dtype=np.float64)
            elif t in ("int", "bool"):
                data = np.array([0 if x is None else int(x) for x in vals], dtype=np.int64)
            else:
                data = np.array(["" if x is None else str(x) for x in vals],
                                dtype=h5py.string_dtype("utf-8"))
            f.create_dataset(c, data=data)
            if null.any():
                f.create_dataset(f"{c}.null", data=null)


def _read_hdf5(path: str) -> list:
    import h5py

    with h5py.File(path, "r") as f:
        columns = json.loads(f.attrs["columns"])
        cols = {}
        for c, t in columns:
            ds = f[c]
            if t == "str":
                vals = [x.decode("utf-8") if isinstance(x, bytes) else str(x) for x in ds[()]]
            elif t == "float":
                vals = [float(x) for x in ds[()]]
            elif t == "bool":
                vals = [bool(x) for x in ds[()]]
            else:
                vals = [int(x) for x in ds[()]]
            if f"{c}.null" in f:
                vals = [None if n else x for x, n in zip(vals, f[f"{c}.null"][()], strict=True)]
            cols[c] = vals
    n = len(next(iter(cols.values()))) if cols else 0
    return [{c: cols[c][i] for c, _ in columns} for i in range(n)]


_WRITERS = {"parquet": _write_parquet, "hdf5": _write_hdf5}
_READERS = {".parquet": _read_parquet, ".h5": _read_hdf5}


def _data_files(folder: str) -> list:
    """The published data files of a checkpoint folder (never the hidden temporaries)."""
    out = []
    for name in sorted(os.listdir(folder)):
        if name.startswith("."):
            continue
        root, ext = os.path.splitext(name)
        if ext in _READERS and (root == "rows" or root.startswith("part-")):
            out.append(os.path.join(folder, name))
    return out


def read_rows(folder: str) -> tuple:
    """``(manifest, {point: row})`` of a checkpoint folder; unreadable parts are skipped.

    Raises
    ------
    ArchiveError
        No manifest, or one that is not a sweep checkpoint's.
    """
    folder = os.fspath(folder)
    path = os.path.join(folder, MANIFEST)
    try:
        with open(path, encoding="utf-8") as f:
            manifest = json.load(f)
    except FileNotFoundError:
        raise ArchiveError(f"{folder!r} is not a sweep checkpoint (no {MANIFEST})") from None
    except (OSError, ValueError) as exc:
        raise ArchiveError(f"{path!r}: unreadable sweep manifest ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("kind") != "hinf_casadi.sweep":
        raise ArchiveError(f"{path!r} is not a hinf_casadi sweep manifest")
    if int(manifest.get("format_version", 0)) > FORMAT_VERSION:
        raise ArchiveError(f"{path!r}: checkpoint format {manifest.get('format_version')} is "
                           f"newer than this hinf_casadi reads ({FORMAT_VERSION})")
    rows: dict = {}
    for file in _data_files(folder):
        reader = _READERS[os.path.splitext(file)[1]]
        try:
            got = reader(file)
        except ImportError:
            raise ParameterError(f"{file!r} is Parquet: install pyarrow to read it "
                                 "(pip install 'hinf_casadi[parquet]')") from None
        except Exception as exc:  # noqa: BLE001 -- a damaged file: its points are redone
            warnings.warn(f"sweep checkpoint: {file!r} is unreadable ({type(exc).__name__}: "
                          f"{exc}); its points will be computed again", HinfCasadiWarning,
                          stacklevel=2)
            continue
        for r in got:
            rows.setdefault(int(r["point"]), r)
    return manifest, rows


class Checkpoint:
    """The open checkpoint of a running sweep (a folder; see the module docstring).

    Parameters
    ----------
    folder : str or os.PathLike
        The checkpoint folder (created with its parents' folder existing).
    manifest : dict
        The sweep's manifest (``fingerprint``, ``description``, ``columns``, ...).
    fmt : str or None
        ``"parquet"``, ``"hdf5"`` or ``None`` (auto; an existing checkpoint keeps its own).
    """

    def __init__(self, folder, manifest: dict, fmt: str | None = None):
        self.folder = os.path.abspath(os.fspath(folder))
        parent = os.path.dirname(self.folder)
        if not os.path.isdir(parent):
            raise ParameterError(f"checkpoint = {os.fspath(folder)!r}: the folder {parent!r} "
                                 "does not exist")
        if os.path.exists(self.folder) and not os.path.isdir(self.folder):
            raise ParameterError(f"checkpoint = {os.fspath(folder)!r} is a file; allowed: a "
                                 "folder (created if missing)")
        if fmt not in (None, "parquet", "hdf5"):
            raise ParameterError(f"checkpoint_format = {fmt!r}; allowed: None, 'parquet', "
                                 "'hdf5'")
        self.manifest = dict(manifest)
        self.fmt = fmt
        self._lock_fd = None
        self.rows: dict = {}
        self._parts: list = []     # small parts published by this run (merged now and then)
        self._merged: list = []    # everything else already in the folder

    # -- open / close ------------------------------------------------------------------------

    def open(self) -> dict:
        """Create or reopen the folder, take the lock, return ``{point: row}`` already done.

        Raises
        ------
        ParameterError
            The folder holds another sweep's checkpoint (a different spec).
        ArchiveError
            Another process is writing this checkpoint, or its manifest is damaged.
        """
        os.makedirs(self.folder, exist_ok=True)
        self._lock()
        try:
            path = os.path.join(self.folder, MANIFEST)
            if os.path.exists(path):
                old, rows = read_rows(self.folder)
                self._compatible(old)
                self.fmt = old["format"]
                self.manifest = old
            else:
                self.fmt = self.fmt or default_format()
                self.manifest.update(kind="hinf_casadi.sweep", format_version=FORMAT_VERSION,
                                     format=self.fmt)
                text = json.dumps(self.manifest, indent=1, sort_keys=True)
                atomic_write(path, lambda tmp: _write_text(tmp, text), overwrite=False,
                             error=ArchiveError, exists_error=ArchiveError)
                rows = {}
            self.rows = rows
            self._merged = [f for f in _data_files(self.folder)
                            if os.path.basename(f).startswith("part-")]
            return dict(rows)
        except BaseException:
            self.close()
            raise

    def _compatible(self, old: dict) -> None:
        if old.get("fingerprint") != self.manifest["fingerprint"]:
            a, b = old.get("description", {}), self.manifest.get("description", {})
            diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            raise ParameterError(
                f"checkpoint {self.folder!r} belongs to another sweep (different "
                f"{', '.join(diff) or 'spec'}); allowed: the same axes, base, requirements, "
                "checks and seed, or a new checkpoint folder")
        if old.get("version") != self.manifest.get("version"):
            warnings.warn(f"sweep checkpoint {self.folder!r} was written by hinf_casadi "
                          f"{old.get('version')}; this is {self.manifest.get('version')}: rows "
                          "computed by the two may differ", HinfCasadiWarning, stacklevel=3)

    def _lock(self) -> None:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return
        fd = os.open(os.path.join(self.folder, ".lock"), os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise ArchiveError(f"checkpoint {self.folder!r} is being written by another sweep "
                               "(its .lock is held)") from None
        self._lock_fd = fd

    def close(self) -> None:
        """Release the lock."""
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._lock_fd)
            self._lock_fd = None

    # -- writing -----------------------------------------------------------------------------

    @property
    def columns(self) -> list:
        """``[(column, type)]`` of the rows."""
        return [tuple(c) for c in self.manifest["columns"]]

    def _publish(self, name: str, rows: list) -> str:
        writer = _WRITERS[self.fmt]
        cols = self.columns
        return atomic_write(os.path.join(self.folder, name),
                            lambda tmp: writer(tmp, rows, cols), overwrite=False,
                            error=ArchiveError, exists_error=ArchiveError)

    def append(self, rows: list) -> None:
        """Publish finished rows as one part file (durable when this returns)."""
        if not rows:
            return
        first = min(int(r["point"]) for r in rows)
        name = f"part-{first:010d}-{uuid.uuid4().hex[:12]}{_EXT[self.fmt]}"
        self._parts.append(self._publish(name, rows))
        for r in rows:
            self.rows.setdefault(int(r["point"]), r)
        if len(self._parts) >= MERGE_AT:
            self._merge()

    def _merge(self) -> None:
        """Merge the small part files into one (published before they are removed).

        Merged parts are not merged again, so the work stays linear in the rows.
        """
        if len(self._parts) < 2:
            return
        rows = []
        for p in self._parts:
            rows += _READERS[os.path.splitext(p)[1]](p)
        rows.sort(key=lambda r: int(r["point"]))
        first = int(rows[0]["point"])
        merged = self._publish(f"part-{first:010d}-{uuid.uuid4().hex[:12]}{_EXT[self.fmt]}",
                               rows)
        for p in self._parts:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(p)
        self._parts = []
        self._merged.append(merged)

    def finalize(self, rows: list) -> str:
        """All rows (product order) as one file ``rows.<ext>``; the parts are removed."""
        target = os.path.join(self.folder, f"rows{_EXT[self.fmt]}")
        writer = _WRITERS[self.fmt]
        cols = self.columns
        atomic_write(target, lambda tmp: writer(tmp, rows, cols), overwrite=True,
                     error=ArchiveError, exists_error=ArchiveError)
        for p in self._parts + self._merged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(p)
        self._parts, self._merged = [], []
        return target


def _write_text(path: str, text: str) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
