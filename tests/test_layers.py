"""The package's layers, as stated in its docstring, hold in the code: no import cycle.

Every ``import`` statement of every module counts -- module-level and inside
functions alike -- and importing ``a.b.c`` counts as importing the packages ``a`` and
``a.b`` too (their ``__init__`` runs first). Imports by name strings
(``importlib.import_module``) are not statements and are not seen: the package uses them
only in the deprecation shims, which point from an old name to its new home.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import hinf_casadi as hc

ROOT = Path(hc.__file__).resolve().parent
PKG = "hinf_casadi"

#: layer of each module (longest matching prefix wins); a module imports only from its
#: own layer or below -- the table of the package docstring
LAYERS = {
    "_version": 0, "exceptions": 0, "_validate": 0, "_deprecation": 0, "_lru": 0,
    "_atomic": 0, "_jsonfmt": 0, "_tables": 0,
    "lft": 1, "norms": 1, "_result": 1, "plotting": 1,
    "structures": 2, "sampling": 2,
    "models": 3, "uncertainty": 3,
    "plant": 4, "scaling": 4, "design": 4, "analysis": 4, "identify": 4,
    "robust": 5,
    "synthesis": 6,
    "dsp": 7,
    "sweeps": 8,
    "paper": 9,
    "io": 10, "cli": 10,
    "": 11,   # the package root
}
#: deprecated module paths (scipy-style shims): imported by nothing in the package
SHIMS = {"frd", "plate", "reference", "benchmark", "archive", "reduction"}


def _modules() -> dict:
    out = {}
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(mod: str, is_pkg: bool, node: ast.AST, known: dict) -> set:
    """Package-relative names of the modules an import statement loads."""
    targets = set()
    if isinstance(node, ast.Import):
        for alias in node.names:
            if alias.name == PKG or alias.name.startswith(PKG + "."):
                targets.add(alias.name[len(PKG) + 1:] if alias.name != PKG else "")
        return targets
    if node.level == 0:
        if node.module is None or not (node.module == PKG or node.module.startswith(PKG + ".")):
            return targets
        base = node.module[len(PKG) + 1:] if node.module != PKG else ""
    else:
        here = mod.split(".") if mod else []
        if not is_pkg:
            here = here[:-1]
        up = node.level - 1
        here = here[:len(here) - up] if up else here
        base = ".".join(here + ([node.module] if node.module else []))
    subs = {f"{base}.{a.name}" if base else a.name for a in node.names}
    found = subs & set(known)   # "from pkg import submodule"
    targets |= found
    if found != subs:           # names defined in the package's __init__ itself
        targets.add(base)
    return targets


def _runtime_nodes(tree: ast.AST):
    """Every node except the bodies of ``if TYPE_CHECKING:`` blocks, which never run."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))


def _graph() -> dict:
    known = _modules()
    graph = {}
    for mod, path in known.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        is_pkg = path.name == "__init__.py"
        edges = set()
        for node in _runtime_nodes(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for t in _resolve(mod, is_pkg, node, known):
                    parts = t.split(".") if t else []
                    # the parent packages run first; the root only counts where a name is
                    # taken from it (it is always loaded already inside the package)
                    # as do the importing module's own packages
                    for i in range(1 if parts else 0, len(parts) + 1):
                        name = ".".join(parts[:i])
                        if i < len(parts) and mod.startswith(name + "."):
                            continue
                        if name in known and name != mod:
                            edges.add(name)
        graph[mod] = edges
    return graph


def _layer(mod: str) -> int:
    best, n = LAYERS[""], -1
    for prefix, layer in LAYERS.items():
        if prefix and (mod == prefix or mod.startswith(prefix + ".")) and len(prefix) > n:
            best, n = layer, len(prefix)
    return best


def _cycles(graph: dict) -> list:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_function_level_imports():
    """The checker is not blind: it finds an import inside a function (the CLI's lazy ones)."""
    graph = _graph()
    assert "synthesis" in graph["cli.commands"] or "synthesis.fixed_order" in str(graph)
    src = (ROOT / "synthesis" / "__init__.py").read_text()
    assert "    from .fixed_order import" in src and "synthesis.fixed_order" in graph["synthesis"]


def test_no_import_cycle_between_package_modules():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles (module-level and function-level imports):\n" + "\n".join(
        " -> ".join(c) for c in cycles)


def test_every_import_goes_down_or_sideways_in_the_layers():
    graph = _graph()
    bad = []
    for mod, edges in graph.items():
        if mod.split(".")[0] in SHIMS and "." not in mod:
            continue
        for t in edges:
            if _layer(t) > _layer(mod):
                bad.append(f"{mod} (layer {_layer(mod)}) imports {t} (layer {_layer(t)})")
    assert not bad, "imports that go up a layer:\n" + "\n".join(sorted(bad))


def test_nothing_imports_a_deprecated_shim():
    graph = _graph()
    users = sorted(f"{m} -> {t}" for m, e in graph.items() for t in e
                   if t in SHIMS and m not in SHIMS)
    assert not users, users


@pytest.mark.parametrize("mod", sorted(_modules()))
def test_every_module_has_a_layer_and_a_docstring(mod):
    path = _modules()[mod]
    assert _layer(mod) in range(12)
    assert ast.get_docstring(ast.parse(path.read_text())), f"{mod} has no module docstring"


def test_the_top_level_is_curated():
    assert len(hc.__all__) <= 50
    assert len(set(hc.__all__)) == len(hc.__all__)
    for name in hc.__all__:
        assert getattr(hc, name) is not None
