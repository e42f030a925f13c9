"""Pareto fronts of sweep tables.

The paper's Controller 2 row is :func:`hinf_casadi.paper.reference_row`.

The functions live in the package's foundation (:mod:`hinf_casadi._tables`), where the
plotting layer uses them too.
"""

from .._tables import DIRECTIONS, default_direction, pareto, parse_objectives, table_rows

__all__ = ["pareto", "DIRECTIONS", "parse_objectives", "table_rows", "default_direction"]
