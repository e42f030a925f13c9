"""The grid over the actuator-error box of eq (10): its sizes and its points (private)."""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError

__all__ = ["grid_sizes", "box_grid"]


def grid_sizes(grid) -> tuple[int, int]:
    """(n_k, n_c) from ``grid``: an int (both axes) or a pair of ints >= 2.

    Parameters
    ----------
    grid : int or (int, int)
        Grid points along Delta_k and Delta_c.

    Returns
    -------
    tuple of int

    Raises
    ------
    ParameterError
        Not an int or a pair of ints, or fewer than 2 points along an axis.
    """
    if isinstance(grid, (int, np.integer)):
        grid = (grid, grid)
    try:
        nk, nc = grid
    except (TypeError, ValueError):
        raise ParameterError(
            f"grid = {grid!r}; allowed: an int or a pair (n_k, n_c) of ints >= 2") from None
    out = []
    for name, n in (("grid[0] (points along Delta_k)", nk), ("grid[1] (points along Delta_c)", nc)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ParameterError(f"{name} = {n!r}; allowed: an int >= 2")
        if n < 2:
            raise ParameterError(
                f"{name} = {n!r}; allowed range: >= 2 (the grid always includes both edges "
                "and the corners of the box; an empty grid has nothing to check)")
        out.append(int(n))
    return out[0], out[1]


def box_grid(box: float, nk: int, nc: int) -> tuple:
    """The grid over [-box, box]^2: its axes and its points, flattened.

    Parameters
    ----------
    box : float
        Half-width of the grid (normalized).
    nk, nc : int
        Points along Delta_k and Delta_c (both ends included).

    Returns
    -------
    delta_k, delta_c : numpy.ndarray
        The axes.
    fk, fc : numpy.ndarray
        Delta_k and Delta_c of the ``nk * nc`` points; point ``i * nc + j`` is
        ``(delta_k[i], delta_c[j])``.
    """
    dks = np.linspace(-box, box, nk)
    dcs = np.linspace(-box, box, nc)
    DK, DC = np.meshgrid(dks, dcs, indexing="ij")
    return dks, dcs, DK.ravel(), DC.ravel()
