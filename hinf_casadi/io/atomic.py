"""Atomic file writes (re-exported from the package's foundation layer)."""

from .._atomic import *  # noqa: F401,F403
from .._atomic import __all__  # noqa: F401
