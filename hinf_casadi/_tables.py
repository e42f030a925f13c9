"""Row tables and their Pareto fronts (pure functions on lists of dicts; private layer).

Used by :mod:`hinf_casadi.sweeps` (``hc.pareto``) and by :mod:`hinf_casadi.plotting`.
"""

from __future__ import annotations

import fnmatch
import math

import numpy as np

from .exceptions import ParameterError

__all__ = ["pareto", "DIRECTIONS", "parse_objectives", "table_rows", "default_direction"]

#: the default direction of known columns (first match wins)
DIRECTIONS = (
    ("gamma", "min"), ("gamma_claimed", "min"), ("alpha_*", "max"), ("beta", "max"),
    ("min_added_damping", "max"), ("order", "min"), ("design_order", "min"),
    ("*_reduction_db_*", "min"), ("*_p2p_db_*", "min"), ("n_unstable", "min"),
    ("wall_time", "min"), ("synthesis_time", "min"), ("check_time", "min"),
)


def default_direction(name: str) -> str | None:
    """The default direction (``"min"``/``"max"``) of a known column, else None."""
    for pat, d in DIRECTIONS:
        if fnmatch.fnmatchcase(name, pat):
            return d
    return None


def parse_objectives(objectives) -> list:
    """``[(column, "max" | "min")]`` from names, ``"max:col"`` / ``"min:col"`` or pairs.

    Parameters
    ----------
    objectives : sequence
        Each ``"column"`` (its direction from :data:`DIRECTIONS`), ``"max:column"``,
        ``"min:column"`` or ``("column", "max")``.

    Returns
    -------
    list of (str, str)
    """
    if isinstance(objectives, str):
        objectives = [objectives]
    out = []
    for ob in objectives:
        if isinstance(ob, str):
            head, sep, tail = ob.partition(":")
            if sep and head.strip().lower() in ("max", "min"):
                name, d = tail.strip(), head.strip().lower()
            else:
                name, d = ob.strip(), default_direction(ob.strip())
                if d is None:
                    raise ParameterError(f"objective {ob!r}: no default direction for this "
                                         "column; allowed: 'max:COLUMN' or 'min:COLUMN'")
        else:
            try:
                name, d = ob
            except (TypeError, ValueError):
                raise ParameterError(f"objective {ob!r}; allowed: 'column', 'max:column', "
                                     "'min:column' or ('column', 'max'|'min')") from None
            d = str(d).lower()
            if d not in ("max", "min"):
                raise ParameterError(f"objective {ob!r}: direction {d!r}; allowed: 'max', "
                                     "'min'")
        out.append((name, d))
    if not out:
        raise ParameterError("objectives is empty; allowed: at least one column")
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise ParameterError(f"objectives repeat a column: {names}")
    return out


def table_rows(table) -> tuple:
    """``(rows, kind)`` of a SweepResult, a list of dicts or a pandas DataFrame."""
    if hasattr(table, "rows") and hasattr(table, "columns") and not hasattr(table, "iloc"):
        return list(table.rows), "rows"
    if hasattr(table, "to_dict") and hasattr(table, "iloc"):
        return table.to_dict("records"), "pandas"
    try:
        rows = list(table)
    except TypeError:
        raise ParameterError(f"table = {type(table).__name__}; allowed: a SweepResult, a list "
                             "of row dicts or a pandas DataFrame") from None
    if not all(isinstance(r, dict) for r in rows):
        raise ParameterError("table rows must be dicts (column -> value)")
    return rows, "rows"


def _number(x) -> float:
    """A float, NaN for anything missing (None, pandas.NA) or not a number."""
    if x is None:
        return math.nan
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def pareto(table, objectives, *, bounds=None, where=None, statuses=("ok",)):
    """The Pareto-optimal (non-dominated) rows of a sweep table.

    A row dominates another when it is at least as good in every objective and
    better in one. Rows with a non-finite objective, outside ``bounds``, rejected
    by ``where`` or with a status not in ``statuses`` are not candidates.

    Parameters
    ----------
    table : SweepResult, list of dict or pandas.DataFrame
        The rows.
    objectives : sequence
        Columns with directions: ``"max:min_added_damping"``, ``"min:design_order"``,
        ``("alpha_sdof", "max")``, or a known column alone (``"gamma"``: min,
        ``"alpha_*"``, ``"beta"``, ``"min_added_damping"``: max, ``"*order"``: min,
        reductions in dB: min; see :data:`DIRECTIONS`).
    bounds : dict, optional
        ``{column: (lo, hi)}`` (either end ``None``): only rows inside, e.g.
        ``{"alpha_sdof": (1.0, None)}``.
    where : callable, optional
        ``where(row) -> bool``: only rows for which it is true.
    statuses : sequence of str or None
        Statuses of candidate rows (default ``("ok",)``; ``None``: any).

    Returns
    -------
    list of dict or pandas.DataFrame
        The front, best first by the first objective (then the next ones); a
        DataFrame for a DataFrame input (its original index), else row dicts.

    Raises
    ------
    ParameterError
        An unknown column, an objective without a direction, bad bounds.

    Examples
    --------
    >>> from hinf_casadi.sweeps import pareto
    >>> rows = [{"status": "ok", "a": 1.0, "b": 3.0}, {"status": "ok", "a": 2.0, "b": 2.0},
    ...         {"status": "ok", "a": 1.5, "b": 1.0}, {"status": "ok", "a": 3.0, "b": 0.5}]
    >>> [(r["a"], r["b"]) for r in pareto(rows, ["max:a", "max:b"])]
    [(3.0, 0.5), (2.0, 2.0), (1.0, 3.0)]
    """
    rows, kind = table_rows(table)
    objs = parse_objectives(objectives)
    known = set().union(*(r.keys() for r in rows)) if rows else set()
    for name, _ in objs:
        if rows and name not in known:
            raise ParameterError(f"objective column {name!r} is not in the table; allowed: "
                                 f"{sorted(known)}")
    lims = {}
    for name, lohi in (bounds or {}).items():
        if rows and name not in known:
            raise ParameterError(f"bounds column {name!r} is not in the table")
        try:
            lo, hi = lohi
        except (TypeError, ValueError):
            raise ParameterError(f"bounds[{name!r}] = {lohi!r}; allowed: (lo, hi), either "
                                 "None") from None
        lims[name] = (-math.inf if lo is None else float(lo), math.inf if hi is None
                      else float(hi))
    if where is not None and not callable(where):
        raise ParameterError(f"where = {where!r}; allowed: a callable row -> bool")
    cand, vecs = [], []
    for i, r in enumerate(rows):
        if statuses is not None and r.get("status") not in statuses:
            continue
        if any(not (lo <= _number(r.get(c)) <= hi) for c, (lo, hi) in lims.items()):
            continue
        if where is not None and not where(r):
            continue
        vec = [_number(r.get(c)) * (1.0 if d == "max" else -1.0) for c, d in objs]
        if not all(math.isfinite(x) for x in vec):
            continue
        cand.append(i)
        vecs.append(vec)
    front = []
    if cand:
        F = np.asarray(vecs, dtype=float)
        # lexicographic best first: nothing later can dominate anything earlier
        order = np.lexsort(tuple(-F[:, j] for j in reversed(range(F.shape[1]))))
        kept = np.empty((0, F.shape[1]))
        for j in order:
            f = F[j]
            if kept.shape[0] and np.any(np.all(kept >= f, axis=1) & np.any(kept > f, axis=1)):
                continue
            kept = np.vstack([kept, f])
            front.append(cand[j])
    if kind == "pandas":
        return table.iloc[front]
    return [rows[i] for i in front]
