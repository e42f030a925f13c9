"""Files: the HDF5 design archive, measured FRF files, strict JSON.

* :mod:`.archive` -- :func:`save_design`, :func:`load_design`, :func:`load_archive`;
* :mod:`.frf_files` -- measured FRFs from CSV, UFF 58 and HDF5, and back;
* :mod:`.h5codec` -- the allow-listed HDF5 mapping of values;
* :func:`to_json` / :func:`dumps` -- strict JSON of any result.
"""

from .._jsonfmt import dumps, to_json
from .archive import (
    FORMAT,
    SCHEMA_VERSION,
    ArchiveExistsError,
    DesignArchive,
    load_archive,
    load_design,
    save_design,
)
from .frf_files import (
    load_structure,
    read_frf_csv,
    read_frf_h5,
    read_uff58,
    save_frf_h5,
    write_frf_csv,
    write_uff58,
)
from .h5codec import ALLOWED_DATACLASSES, register_dataclass

__all__ = ["FORMAT", "SCHEMA_VERSION", "ALLOWED_DATACLASSES", "ArchiveExistsError",
           "DesignArchive", "load_archive", "load_design", "register_dataclass", "save_design",
           "load_structure", "read_frf_csv", "read_frf_h5", "read_uff58", "save_frf_h5",
           "write_frf_csv", "write_uff58", "to_json", "dumps"]
