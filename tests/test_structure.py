"""The package's structure, read from the source (ast; nothing of terrainrun is imported): no
module imports from a higher layer, no import circle (imports inside functions count too), a
thin command line, and bounds on the length of functions and of positional argument lists.

Layers, bottom to top (``LAYERS``): a module may import from its own layer and the ones below.
Within the top library layer (analysis, validation, experiments) the packages must not import
each other in a circle either. An import is counted where it is written (``from terrainrun.a
import b`` is an import of ``terrainrun.a.b`` when that is a module, else of ``terrainrun.a``);
the package ``__init__`` that Python runs on the way is not.
"""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "terrainrun"

# bottom to top; a module's layer is that of its first name below terrainrun
LAYERS = (
    ("common", "config", "versions", "outputs", "reference", "rendering", "video"),
    ("physics",),
    ("model",),
    ("sim",),
    ("envs", "_autoregister", ""),               # "": the package itself (it installs the registration hook)
    ("training",),
    ("analysis", "validation", "experiments", "bench", "time_to_speed"),
    ("cli",),
)
TOP_LIBRARY = ("analysis", "validation", "experiments")
CLI_MAX_LINES = 60            # a command-line function: parse, call the library, print
MAX_LINES = 100               # any function or method, from its def to the end of its body
MAX_POSITIONAL = 10           # positional arguments of one call (a *args counts as one)
PARSER_BUILDERS = ("add_parser", "build_parser")




def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
TREES = {name: ast.parse(path.read_text(), str(path)) for name, path in MODULES.items()}


def _owner(name: str) -> str | None:
    """The module ``name`` is, or the module it is an attribute of."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(module: str) -> set[tuple[str, int]]:
    """(imported terrainrun module, line) of every import in ``module``, at any depth."""
    package = module if MODULES[module].name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(TREES[module]):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        for name in names:
            target = _owner(name) if name.split(".")[0] == "terrainrun" else None
            if target is not None and target != module:
                found.add((target, node.lineno))
    return found


GRAPH = {m: {t for t, _ in _imports(m)} for m in MODULES}


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _layer(module: str) -> int:
    for k, names in enumerate(LAYERS):
        if _top(module) in names:
            return k
    raise AssertionError(f"{module} is in no layer of LAYERS: add its package to the table")


def _upward() -> set[tuple[str, str]]:
    return {(m, t) for m in MODULES for t in GRAPH[m] if _layer(t) > _layer(m)}


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def _functions(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node, node.end_lineno - node.lineno + 1


def _where(path: Path) -> str:
    return str(path.relative_to(PACKAGE.parent))


# ---------------------------------------------------------------- (a) layers
def test_every_module_has_a_layer():
    for module in MODULES:
        _layer(module)


def test_no_module_imports_from_a_higher_layer():
    lines = {(m, t): ln for m in MODULES for t, ln in _imports(m)}
    bad = sorted(_upward())
    assert not bad, "imports from a higher layer:\n" + "\n".join(
        f"  {_where(MODULES[m])}:{lines[m, t]}: {m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
        for m, t in bad)


def test_the_packages_of_the_top_library_layer_import_each_other_in_no_circle():
    packages = {p: set() for p in TOP_LIBRARY}
    for m in MODULES:
        for t in GRAPH[m]:
            if _top(m) in packages and _top(t) in packages and _top(m) != _top(t):
                packages[_top(m)].add(_top(t))
    assert not _circles(packages), f"the packages import each other in a circle: {packages}"


# ---------------------------------------------------------------- (b) circles
def test_no_import_circle_among_the_modules():
    circles = _circles(GRAPH)
    assert not circles, "import circles (module- and function-level imports):\n" + "\n".join(
        "  " + " <-> ".join(c) for c in circles)


# ---------------------------------------------------------------- (c) a thin command line
def test_command_line_functions_are_short():
    long = [f"{_where(p)}:{fn.lineno} {fn.name} ({n} lines)"
            for p in sorted((PACKAGE / "cli").glob("*.py")) for fn, n in _functions(p)
            if n > CLI_MAX_LINES and fn.name not in PARSER_BUILDERS]
    assert not long, f"cli functions longer than {CLI_MAX_LINES} lines (library code belongs below cli):\n  " \
        + "\n  ".join(long)


# ---------------------------------------------------------------- (d), (e) bounds
def _long_functions() -> list[str]:
    return [f"{_where(p)}:{fn.lineno} {fn.name} ({n} lines)"
            for p in MODULES.values() for fn, n in _functions(p) if n > MAX_LINES]


def _long_calls() -> list[str]:
    out = []
    for p in MODULES.values():
        for node in ast.walk(ast.parse(p.read_text(), str(p))):
            if isinstance(node, ast.Call) and len(node.args) > MAX_POSITIONAL:
                out.append(f"{_where(p)}:{node.lineno} {ast.unparse(node.func)}(...) ({len(node.args)} positional)")
    return out


def test_no_function_is_longer_than_100_lines():
    assert not _long_functions(), "\n".join(_long_functions())


def test_no_call_passes_more_than_10_positional_arguments():
    assert not _long_calls(), "\n".join(_long_calls())
