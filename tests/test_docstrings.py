"""Every public callable has a numpydoc docstring documenting each of its parameters."""

from __future__ import annotations

import inspect
import re

import pytest

import hinf_casadi as hc


def _public():
    for name in hc.__all__:
        obj = getattr(hc, name)
        if inspect.isclass(obj) and issubclass(obj, BaseException):
            continue
        if callable(obj):
            yield name, obj


def _documented_params(doc: str) -> set[str]:
    names = set()
    section = r"\n\s*(?:Parameters|Attributes)\n\s*-{3,}\n(.*?)(?=\n\s*[A-Z][a-z ]+\n\s*-{3,}|\Z)"
    for sec in re.finditer(section, doc, re.S):
        for line in sec.group(1).splitlines():
            mm = re.match(r"^\s{0,8}([A-Za-z_][\w, *]*?)\s*:", line)
            if mm:
                for n in mm.group(1).split(","):
                    names.add(n.strip().lstrip("*"))
    return names


@pytest.mark.parametrize(("name", "obj"), list(_public()))
def test_docstring_documents_signature(name, obj):
    doc = inspect.getdoc(obj)
    assert doc, f"{name} has no docstring"
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        pytest.skip(f"no signature for {name}")
    params = [p for p in sig.parameters if p not in ("self", "cls")
              and sig.parameters[p].kind not in (inspect.Parameter.VAR_POSITIONAL,
                                                 inspect.Parameter.VAR_KEYWORD)]
    if not params:
        return
    documented = _documented_params(doc)
    if inspect.isclass(obj) and target.__doc__:
        documented |= _documented_params(inspect.getdoc(target))
    missing = [p for p in params if p not in documented]
    assert not missing, f"{name}: parameters {missing} are not documented"
