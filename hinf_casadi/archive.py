"""Deprecated module path: the archive is :mod:`hinf_casadi.io` (removed in 0.3)."""

import warnings as _warnings

from .io.archive import *  # noqa: F403
from .io.archive import __all__ as _all
from .io.h5codec import ALLOWED_DATACLASSES, register_dataclass  # noqa: F401
from .paper import PaperFRF, paper_frf  # noqa: F401  (moved to hinf_casadi.paper)

__all__ = [*_all, "ALLOWED_DATACLASSES", "register_dataclass", "PaperFRF", "paper_frf"]

_warnings.warn("hinf_casadi.archive is deprecated and will be removed in hinf_casadi 0.3; "
               "use hinf_casadi.io (or the top-level hinf_casadi names)", DeprecationWarning,
               stacklevel=2)
