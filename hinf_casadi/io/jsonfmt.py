"""Strict JSON of results (re-exported from the package's foundation layer)."""

from .._jsonfmt import *  # noqa: F401,F403
from .._jsonfmt import __all__  # noqa: F401
