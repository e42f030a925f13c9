"""Every public function that takes ``**kwargs`` rejects a keyword it does not know.

In the spirit of python-control's kwargs test: a misspelt option must raise, naming it,
never be dropped silently. The table below must list every such function in the public
API (the first test fails when a new one appears without an entry).
"""

from __future__ import annotations

import inspect

import pytest

import hinf_casadi as hc


def _regular_plant():
    return hc.paper.reference_plant("ncf_unstable")


#: public function name -> [(call with one bogus keyword added, what the error must say)]
CALLS = {
    "synthesize": [
        (lambda **kw: hc.synthesize(_regular_plant(), **kw), "unknown option"),
        (lambda **kw: hc.synthesize(_regular_plant(), method="lmi", **kw), "unknown option"),
        (lambda **kw: hc.synthesize(_regular_plant(), order=0, **kw), "unknown option"),
    ],
}


def _kwargs_functions():
    out = []
    for name in hc.__all__:
        obj = getattr(hc, name)
        if not callable(obj) or (inspect.isclass(obj) and issubclass(obj, BaseException)):
            continue
        try:
            sig = inspect.signature(obj)
        except (TypeError, ValueError):
            continue
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values()):
            out.append(name)
    return sorted(out)


def test_table_lists_every_kwargs_function():
    assert _kwargs_functions() == sorted(CALLS)


@pytest.mark.parametrize(("name", "i"), [(n, i) for n, calls in CALLS.items()
                                         for i in range(len(calls))])
def test_unknown_keyword_is_rejected(name, i):
    call, fragment = CALLS[name][i]
    with pytest.raises((TypeError, hc.ParameterError), match=fragment) as exc:
        call(no_such_option_xyz=1)
    assert "no_such_option_xyz" in str(exc.value)


def test_option_of_the_other_full_order_path_is_rejected():
    """method='auto' picks Riccati here; an LMI-only option must not vanish."""
    with pytest.raises(hc.ParameterError, match="solver"):
        hc.synthesize(_regular_plant(), solver="CLARABEL")
