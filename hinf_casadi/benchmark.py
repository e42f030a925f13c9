"""Deprecated module path (removed in 0.3): the benchmark is :mod:`hinf_casadi.paper.benchmark`."""

from ._deprecation import moved_attribute

_MOVED = {name: "hinf_casadi.paper.benchmark" for name in (
    "SCHEMA", "Evaluator", "add_arguments", "build_parser", "controller_from_json", "execute",
    "main", "markdown", "plot", "run", "validate_args")}


def __getattr__(name):
    return moved_attribute(__name__, name, _MOVED)
