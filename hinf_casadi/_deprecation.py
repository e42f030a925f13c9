"""Deprecated names kept for one release (private): aliases that warn on use."""

from __future__ import annotations

import functools
import warnings

__all__ = ["deprecated_alias", "deprecated_function"]

#: the release after which the deprecated names are removed
REMOVED_IN = "0.3"


def _warn(old: str, new: str, stacklevel: int) -> None:
    warnings.warn(f"{old} is deprecated and will be removed in hinf_casadi {REMOVED_IN}; "
                  f"use {new}", DeprecationWarning, stacklevel=stacklevel)


def deprecated_alias(old: str, new: str) -> property:
    """A read-only property ``old`` returning attribute ``new``, with a DeprecationWarning."""

    def get(self):
        _warn(f"{type(self).__name__}.{old}", f".{new}", 3)
        return getattr(self, new)

    return property(get, doc=f"Deprecated alias of :attr:`{new}`.")


def deprecated_function(func, old: str):
    """``func`` under its old name ``old``, warning on every call."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        _warn(old, func.__name__, 3)
        return func(*args, **kwargs)

    wrapper.__doc__ = f"Deprecated alias of :func:`{func.__name__}`.\n\n" + (func.__doc__ or "")
    wrapper.__name__ = old
    return wrapper


def moved_attribute(module: str, name: str, table: dict):
    """Module ``__getattr__`` body for names moved elsewhere (scipy-style shims).

    Parameters
    ----------
    module : str
        The module whose attribute is requested (``__name__`` of the caller).
    name : str
        The attribute.
    table : dict
        ``{old name: new module}`` or ``{old name: (new module, new name)}``. Every new
        module lies on a lower layer than ``module`` (or beside it), so the lazy import
        closes no cycle.

    Returns
    -------
    object
        The attribute from its new place, after a DeprecationWarning naming that place.

    Raises
    ------
    AttributeError
        ``name`` is not in the table.
    """
    import importlib

    target = table.get(name)
    if target is None:
        raise AttributeError(f"module {module!r} has no attribute {name!r}")
    new_module, new_name = target if isinstance(target, tuple) else (target, name)
    _warn(f"{module}.{name}", f"{new_module}.{new_name}", 3)
    return getattr(importlib.import_module(new_module), new_name)


def keywords_after_controller(names: tuple, legacy=None):
    """Decorator: ``f(controller, *, ...)`` that still accepts the pre-0.2.1 positional forms.

    Parameters
    ----------
    names : tuple of str
        The keyword parameters that used to be positional after the controller, in their
        old order: ``f(K, a, b)`` becomes ``f(K, a=a, b=b)`` with a DeprecationWarning.
    legacy : callable, optional
        ``legacy(args) -> dict or None``: recognizes an old call form with another order
        (e.g. ``(structure, actuator, controller)``) and returns every argument by name,
        ``controller`` included; ``None`` when ``args`` is not that form.

    Returns
    -------
    callable
        The decorator. The wrapped function keeps its signature and docstring.
    """

    def deco(func):
        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            if len(args) <= 1:
                return func(*args, **kwargs)
            mapped = legacy(args) if legacy is not None else None
            if mapped is not None:
                form = ", ".join(mapped)
                kws = ", ".join(f"{k}=..." for k in mapped if k != "controller")
                _warn(f"{func.__name__}({form}) with positional arguments",
                      f"{func.__name__}(controller, {kws})", 3)
            else:
                extra = args[1:]
                if len(extra) > len(names):
                    raise TypeError(f"{func.__name__}() takes the controller positionally and "
                                    f"at most {len(names)} more (deprecated) positional "
                                    f"arguments, got {len(extra)}")
                mapped = dict(zip(names, extra, strict=False))
                _warn(f"{func.__name__}(controller, {', '.join(mapped)}) with positional "
                      "arguments", f"keywords: {', '.join(k + '=' for k in mapped)}", 3)
                mapped = {"controller": args[0], **mapped}
            clash = set(mapped) & set(kwargs)
            if clash:
                raise TypeError(f"{func.__name__}() got multiple values for "
                                f"{', '.join(sorted(clash))}")
            controller = mapped.pop("controller")
            return func(controller, **mapped, **kwargs)

        return wrapper

    return deco
