"""The one small protocol every result shares: ``summary()``, ``to_dict()``, ``plot()``.

Every result of the package (a :class:`~hinf_casadi.Design`, a robustness, passivity or
sampled-passivity report, an implementation, a damping limit, a sweep, ...) derives
from :class:`Result`:

* ``summary()`` -- one human-readable line (each result writes its own);
* ``to_dict()`` -- plain data (dicts, lists, finite floats or ``"nan"``/``"inf"``
  strings, complex numbers as ``{"re", "im"}``), ready for :func:`json.dumps`;
* ``plot(**kwargs)`` -- its standard figure, drawn by :mod:`hinf_casadi.plotting`
  (a ``matplotlib.figure.Figure``; results without a figure raise ``TypeError``).
"""

from __future__ import annotations

from ._jsonfmt import to_json

__all__ = ["Result"]


class Result:
    """Base of every result: the shared protocol (mixin; no fields of its own)."""

    __slots__ = ()

    #: name of the :mod:`hinf_casadi.plotting` function that draws this result (None: none)
    _plotter: str | None = None

    def summary(self) -> str:
        """One line describing the result."""
        raise NotImplementedError(f"{type(self).__name__} has no summary")

    def to_dict(self, *, arrays: bool = True) -> dict:
        """The result as plain data (strict JSON values; see :func:`hinf_casadi.io.to_json`).

        Parameters
        ----------
        arrays : bool
            Include numpy-array fields (grid maps, frequency curves); False gives a
            short record.

        Returns
        -------
        dict
        """
        out = to_json(self, arrays=arrays)
        if not isinstance(out, dict):
            out = {"value": out}
        out.setdefault("kind", type(self).__name__)
        return out

    def plot(self, **kwargs):
        """The result's standard figure (see :mod:`hinf_casadi.plotting`).

        Parameters
        ----------
        **kwargs
            Passed to the plotting function.

        Returns
        -------
        matplotlib.figure.Figure

        Raises
        ------
        TypeError
            This kind of result has no standard figure.
        """
        if self._plotter is None:
            raise TypeError(f"{type(self).__name__} has no standard figure")
        from . import plotting

        return getattr(plotting, self._plotter)(self, **kwargs)
