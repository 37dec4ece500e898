"""The package's import structure (docs/DESIGN.md, "Layers"): no import cycles between modules, and no
package imports one above it in the layer order.  Read from the source with ``ast`` (imports inside
functions count: a cycle hidden in a function is still a cycle)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "brdfkit"

#: brdfkit's packages and top-level modules from the bottom up (docs/DESIGN.md, "Layers"): each may import only
#: those before it.  A dotted entry is a module with a layer of its own, below its package: the planner's
#: structural proofs (plan.structure: geometry only) are read by the renderers, whose pilots the rest of the
#: planner runs.  The benchmarks are commands that use the command line's option helpers.
#: ``brdfkit`` itself (``__init__``: the version and lazy exports) is below everything.
LAYERS = (
    "brdfkit", "errors", "progress", "cluster", "backend", "colour", "io", "params", "spectra", "transform", "display",
    "brdf", "npr", "effects", "lights", "scene", "plan.structure", "compare", "render", "plan", "testing", "fit", "plot",
    "explore", "report", "sweep", "lecture", "validate", "cli", "bench", "__main__",
)


def _modules() -> dict[str, Path]:
    mods = {}
    for f in ROOT.rglob("*.py"):
        parts = list(f.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = f
    return mods


def _imports(mods: dict[str, Path]) -> dict[str, set[str]]:
    """module -> the brdfkit modules it imports (a name imported from a package resolves to its submodule
    where one of that name exists)."""
    def resolve(module: str, pkg: str, level: int, name: str | None) -> str | None:
        if level:
            base = pkg.split(".")[: len(pkg.split(".")) - level + 1]
            module = ".".join(base + ([module] if module else []))
        for cand in ([f"{module}.{name}"] if name else []) + [module]:
            if cand in mods:
                return cand
        return None

    graph = {}
    for m, f in mods.items():
        pkg = m if f.name == "__init__.py" else m.rsplit(".", 1)[0]
        deps = set()
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                for a in node.names:
                    d = resolve(node.module or "", pkg, node.level, a.name)
                    if d and d != m:
                        deps.add(d)
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name in mods and a.name != m}
        graph[m] = deps
    return graph


def _layer(module: str) -> str:
    """The entry of :data:`LAYERS` a module belongs to: the longest one naming it or a package above it."""
    parts = module.split(".")
    if len(parts) == 1:
        return parts[0]
    for n in range(len(parts) - 1, 1, -1):
        if ".".join(parts[1:n + 1]) in LAYERS:
            return ".".join(parts[1:n + 1])
    return parts[1]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), package ``__init__`` files left out:
    they re-export lazily and are imported by everything below them."""
    inits = {m for m in graph if (ROOT.parent / m.replace(".", "/") / "__init__.py").is_file()}
    g = {m: d - inits for m, d in graph.items() if m not in inits}
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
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

    for v in g:
        if v not in index:
            visit(v)
    return out


@pytest.fixture(scope="module")
def graph():
    return _imports(_modules())


def test_every_package_has_a_layer():
    missing = sorted({_layer(m) for m in _modules()} - set(LAYERS))
    assert not missing, f"give these a place in LAYERS (and docs/DESIGN.md): {missing}"


def test_no_import_cycles(graph):
    assert _cycles(graph) == []


def test_no_import_runs_up_the_layers(graph):
    rank = {name: i for i, name in enumerate(LAYERS)}
    upward = sorted(f"{m} -> {d}" for m, deps in graph.items() for d in deps
                    if rank[_layer(d)] > rank[_layer(m)])
    assert upward == []


def test_the_checks_see_a_cycle_and_an_upward_import():
    """The checks themselves: a made-up graph with one of each is caught."""
    fake = {"brdfkit.render.a": {"brdfkit.render.b"}, "brdfkit.render.b": {"brdfkit.render.a", "brdfkit.cli.x"},
            "brdfkit.cli.x": set()}
    assert _cycles(fake) == [["brdfkit.render.a", "brdfkit.render.b"]]
    rank = {name: i for i, name in enumerate(LAYERS)}
    assert [(m, d) for m, deps in fake.items() for d in deps if rank[_layer(d)] > rank[_layer(m)]] == \
        [("brdfkit.render.b", "brdfkit.cli.x")]
