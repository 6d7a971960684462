"""Refuses an import circle in the Rust core and in the Python package, and an upward import
between the Python package's floors.

Rust (``crates/phri-core/src``): a module is a top-level file or folder of ``src/`` (``model/``,
``residuals/``, ``detection.rs``, ...); every ``crate::x`` / ``$crate::x`` path and every
``super::`` path that leaves a top-level module is an arrow from the file's module to ``x``.
``lib.rs`` (the root, which re-exports everything) is not a module; a path through the root's
public ``defaults`` module resolves each name to the module it re-exports it from.

Python (``python/phri``): a module is a subpackage or top-level module of ``phri``
(``phri._core`` is ``core``); every import, also inside a function, is an arrow, except those
under ``if TYPE_CHECKING:``. ``from phri import Name`` resolves ``Name`` through the imports of
``phri/__init__.py``. The floors, from the top: cli → report → analysis → experiments, safety →
calibration → replay → sim → io → core; an arrow from a floor to a higher one is refused like a
circle. ``calibration`` (every threshold calibration: the rule, through simulated runs, on a
log's window, per sweep setting) sits below its callers — the log analysis, the experiments and
the sweep — and above ``replay`` (the residuals it calibrates are read or replayed over the
runs' logs), which sits above ``sim`` (a simulated run's scenario says what its controller knew).
The core's floor holds the extension and the modules ``import phri`` loads with it: the errors,
the argument checks, the file helpers, the `Log` and the batch loop's wrapper (``_errors``,
``_checks``, ``_files``, ``_log``, ``_batch``).

Run from the repository root: ``python tools/check_layers.py`` (exit 0, or 1 naming each circle
and upward arrow). ``--rust DIR`` and ``--python DIR`` check other trees (the tests use them).
"""

from __future__ import annotations

import argparse
import ast
import itertools
import re
import sys
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: The Python package's floors, from the top; modules on one floor may not import each other
#: in a circle, and none imports a floor above its own.
FLOORS: tuple[tuple[str, ...], ...] = (
    ("cli",),
    ("report",),
    ("analysis",),
    ("experiments", "safety"),
    ("calibration",),
    ("replay",),
    ("sim",),
    ("io",),
    ("core", "_errors", "_checks", "_files", "_log", "_batch"),
)

#: Known upward arrows, each with why it is still there: reported, not refused (none today).
ALLOWED: dict[tuple[str, str], str] = {}

Graph = dict[str, dict[str, str]]  # module -> {imported module: where (file:line)}

_RUST_PATH = re.compile(r"(?<![\w:])\$?crate::((?:\{[^}]*\})|\w+)(?:::(\w+))?")
_RUST_SUPER = re.compile(r"(?<![\w:])((?:super::)+)(\w+)(?:::(\w+))?")


def _strip_rust(line: str) -> str:
    """The line without its comment (doc comments hold links, not imports) or string literals."""
    line = re.sub(r'"(?:\\.|[^"\\])*"', '""', line)
    i = line.find("//")
    return line if i < 0 else line[:i]


def _rust_module_path(src: Path, file: Path) -> list[str]:
    parts = list(file.relative_to(src).with_suffix("").parts)
    if parts[-1] in ("mod", "lib"):
        parts.pop()
    return parts


def _facade(src: Path) -> dict[str, str]:
    """Name → module for the root's inline `pub mod defaults { pub use crate::x::…::{…}; }`."""
    lib = src / "lib.rs"
    text = lib.read_text(encoding="utf-8") if lib.exists() else ""
    m = re.search(r"pub mod defaults \{(.*?)\n\}", text, re.S)
    names: dict[str, str] = {}
    uses = r"pub use crate::(\w+)(?:::\w+)*::(\{[^}]*\}|\w+|\*);"
    for use in re.finditer(uses, m[1] if m else ""):
        module = "defaults" if use[1] == "constants" else use[1]
        for name in re.findall(r"\w+", use[2]):
            names[name] = module
    return names


def rust_graph(src: Path) -> Graph:
    """The arrows between the top-level modules of a crate's `src/`."""
    facade = _facade(src)
    graph: Graph = {}
    for file in sorted(src.rglob("*.rs")):
        path = _rust_module_path(src, file)
        if not path:
            continue  # lib.rs
        # `#[path = "defaults.rs"] mod constants;`: the file's module is `defaults`.
        here = path[0]
        graph.setdefault(here, {})
        for no, raw in enumerate(file.read_text(encoding="utf-8").splitlines(), 1):
            line = _strip_rust(raw)
            targets: list[tuple[str, str | None]] = []
            for m in _RUST_PATH.finditer(line):
                if m[1].startswith("{"):
                    inner = m[1][1:-1]
                    targets += [(seg.split("::")[0].strip(), None) for seg in inner.split(",")]
                else:
                    targets.append((m[1], m[2]))
            for m in _RUST_SUPER.finditer(line):
                up = m[1].count("super::")
                base = path[: max(len(path) - up, 0)]
                if not base:  # left the top-level module: the next segment names one
                    targets.append((m[2], m[3]))
            for first, second in targets:
                if first == "constants":
                    first = "defaults"
                if first == "defaults" and second in facade:
                    first = facade[second]
                if first and first != here and first not in ("self", "super", "crate"):
                    graph[here].setdefault(first, f"{file.relative_to(src)}:{no}")
    known = set(graph)
    return {m: {t: w for t, w in ts.items() if t in known} for m, ts in graph.items()}


def _py_module(pkg: Path, file: Path) -> str | None:
    parts = file.relative_to(pkg).with_suffix("").parts
    if parts == ("__init__",):
        return None
    name = parts[0]
    return "core" if name == "_core" else name


def _absolute(pkg_name: str, file_parts: tuple[str, ...], node: ast.ImportFrom) -> str:
    """The absolute module an ImportFrom names (`from ..x import y` resolved)."""
    if node.level == 0:
        return node.module or ""
    package = [pkg_name, *file_parts[:-1]]  # a module's package; an __init__'s is its own
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(tree: ast.Module) -> Iterable[ast.Import | ast.ImportFrom]:
    """Every import of a module, except under `if TYPE_CHECKING:`."""
    stack: list[ast.AST] = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            stack.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def python_graph(pkg: Path) -> Graph:
    """The arrows between the subpackages and top-level modules of a package."""
    name = pkg.name
    subs = {p.name for p in pkg.iterdir() if (p / "__init__.py").exists()}
    subs |= {p.stem for p in pkg.glob("*.py") if p.stem != "__init__"} | {"core"}

    def node_of(dotted: str) -> str | None:
        parts = dotted.split(".")
        if parts[0] != name or len(parts) < 2:
            return None
        return "core" if parts[1] == "_core" else parts[1]

    root_names: dict[str, str] = {}
    init = pkg / "__init__.py"
    if init.exists():
        for node in _imports(ast.parse(init.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                target = node_of(_absolute(name, ("__init__",), node))
                for alias in node.names:
                    if target:
                        root_names[alias.asname or alias.name] = target

    graph: Graph = {}
    for file in sorted(pkg.rglob("*.py")):
        here = _py_module(pkg, file)
        if here is None:
            continue
        graph.setdefault(here, {})
        parts = file.relative_to(pkg).with_suffix("").parts
        tree = ast.parse(file.read_text(encoding="utf-8"), str(file))
        for node in _imports(tree):
            targets: list[str | None] = []
            if isinstance(node, ast.Import):
                targets = [node_of(a.name) for a in node.names]
            else:
                module = _absolute(name, parts, node)
                if module == name:  # from phri import x
                    for alias in node.names:
                        n = "core" if alias.name == "_core" else alias.name
                        targets.append(n if n in subs else root_names.get(alias.name))
                else:
                    targets.append(node_of(module))
            for t in targets:
                if t and t != here:
                    graph[here].setdefault(t, f"{file.relative_to(pkg)}:{node.lineno}")
    return graph


def cycles(graph: Graph) -> list[list[str]]:
    """The strongly connected components with more than one module (sorted names each): every
    module of one reaches every other, through at least one circle."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []
    counter = 0

    def visit(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, {})):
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
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _circle(graph: Graph, comp: list[str]) -> list[str]:
    """One closed path through a component: comp[0] → … → comp[0] (breadth-first)."""
    members = set(comp)
    start = comp[0]
    prev: dict[str, str] = {}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(graph.get(v, {})):
            if w not in members:
                continue
            if w == start:
                path = [v]
                while path[-1] != start:
                    path.append(prev[path[-1]])
                return [*reversed(path), start]
            if w not in prev:
                prev[w] = v
                queue.append(w)
    return [*comp, start]


def upward(graph: Graph, floors: tuple[tuple[str, ...], ...] = FLOORS) -> list[tuple[str, str]]:
    """The arrows from a floor to a higher one (floor 0 is the top)."""
    level = {m: i for i, floor in enumerate(floors) for m in floor}
    return sorted(
        (a, b)
        for a, targets in graph.items()
        for b in targets
        if a in level and b in level and level[b] < level[a]
    )


def _describe(graph: Graph, comp: list[str]) -> str:
    """The component's modules and one circle through its first, hop by hop with where."""
    path = _circle(graph, comp)
    hops = "; ".join(f"{a} → {b} ({graph[a][b]})" for a, b in itertools.pairwise(path))
    among = f"{len(comp)} modules ({', '.join(comp)})"
    return f"import circle among {among}, e.g. {' → '.join(path)}: {hops}"


def check(rust_src: Path | None, python_pkg: Path | None) -> list[str]:
    """The problems found, one line each (empty: none)."""
    problems: list[str] = []
    if rust_src is not None:
        g = rust_graph(rust_src)
        for c in cycles(g):
            problems.append(f"{rust_src}: {_describe(g, c)}")
    if python_pkg is not None:
        g = python_graph(python_pkg)
        allowed = {edge for edge in ALLOWED if edge[1] in g.get(edge[0], {})}
        pruned = {a: {b: w for b, w in t.items() if (a, b) not in allowed} for a, t in g.items()}
        for c in cycles(pruned):
            problems.append(f"{python_pkg}: {_describe(pruned, c)}")
        for a, b in upward(pruned):
            problems.append(f"{python_pkg}: upward import {a} → {b} ({g[a][b]})")
        for a, b in sorted(allowed):
            print(f"allowed upward import {a} → {b} ({g[a][b]}): {ALLOWED[(a, b)]}")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rust", type=Path, default=ROOT / "crates/phri-core/src")
    parser.add_argument("--python", type=Path, default=ROOT / "python/phri")
    args = parser.parse_args(argv)
    problems = check(args.rust, args.python)
    for p in problems:
        print(p, file=sys.stderr)
    if not problems:
        print("no import circle, no upward import")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
