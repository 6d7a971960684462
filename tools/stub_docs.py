"""Writes the extension's docstrings from its type stub.

The stub ``python/phri/_core.pyi`` is the one source of every docstring of ``phri._core``: this
script reads it and writes ``crates/phri-py/src/docs.rs``, a macro ``doc!`` with one arm per
documented name (``doc!(Controller)``, ``doc!(Controller.step)``, ``doc!(simulate)``), which the
binding's items take as ``#[doc = doc!(…)]``. So ``help()`` at runtime, the stub that type
checkers and editors read, and the API reference built from the stub say the same words, and
``tests/test_stub_agreement.py`` checks it against the built module.

The text signatures with defaults are written here too, from the stub's parameters (`SIGNED`):
each such docstring starts with ``name(parameters)`` and ``--``, the form CPython reads
``__text_signature__`` from (what ``inspect.signature`` and ``help()`` show), and the binding's
item says ``text_signature = None``. A default is then written in the core (the value the
binding passes) and in the stub (checked against the core's ``phri.DEFAULTS`` by the test), not
a third time in the binding.

Usage: ``python tools/stub_docs.py`` (rewrite) or ``python tools/stub_docs.py --check`` (exit 1
when the generated file is stale). Standard library only.
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUB = ROOT / "python" / "phri" / "_core.pyi"
OUT = ROOT / "crates" / "phri-py" / "src" / "docs.rs"

#: Names the stub documents that never carry a docstring of their own at runtime: the
#: constructor's words are the class's (CPython gives ``__new__`` a fixed text).
CONSTRUCTORS = ("__new__", "__init__")

#: The classes (their constructor's parameters) and functions whose text signature this script
#: writes from the stub. Their binding also takes ``**kwargs``, to refuse an unknown keyword
#: with a message that names the accepted ones (read back from this signature), and the
#: signature shows it.
SIGNED = (
    "CollisionDetector",
    "ContactEstimator",
    "Controller",
    "MomentumObserver",
    "Plant",
    "fourier_trajectory",
    "identify",
    "max_stable_kc",
    "replay_contact",
    "replay_reaction_estimate",
    "zero_phase_velocity",
)


def stub_docs(path: Path = STUB) -> dict[str, str]:
    """{dotted name: docstring (cleaned as ``inspect.cleandoc`` does)} of every class, function,
    method and property in the stub, in source order; the first docstring of a name wins."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs: dict[str, str] = {}

    def visit(body: list[ast.stmt], prefix: str) -> None:
        for node in body:
            if not isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                continue
            if node.name in CONSTRUCTORS:
                continue
            name = prefix + node.name
            doc = ast.get_docstring(node, clean=True)
            if doc is not None and name not in docs:
                docs[name] = doc
            if isinstance(node, ast.ClassDef):
                visit(node.body, name + ".")

    visit(tree.body, "")
    return docs


def _default(node: ast.expr) -> str:
    """A default as the text signature shows it (strings in double quotes)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return '"' + node.value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return ast.unparse(node)


def _parameters(fn: ast.FunctionDef | ast.AsyncFunctionDef, drop_first: bool) -> str:
    """``(a, b=1, *, c=None, **kwargs)`` of a stub function (without ``self``/``cls`` when
    `drop_first`), ``**kwargs`` added when the stub has no catch-all."""
    a = fn.args
    positional = [*a.posonlyargs, *a.args]
    defaults: list[ast.expr | None] = [None] * (len(positional) - len(a.defaults))
    defaults += a.defaults
    parts: list[str] = []
    for i, (arg, d) in enumerate(zip(positional, defaults, strict=True)):
        if not (drop_first and i == 0):
            parts.append(arg.arg if d is None else f"{arg.arg}={_default(d)}")
        if a.posonlyargs and arg is a.posonlyargs[-1]:
            parts.append("/")
    if a.vararg is not None:
        parts.append("*" + a.vararg.arg)
    elif a.kwonlyargs:
        parts.append("*")
    for arg, kd in zip(a.kwonlyargs, a.kw_defaults, strict=True):
        parts.append(arg.arg if kd is None else f"{arg.arg}={_default(kd)}")
    parts.append("**" + (a.kwarg.arg if a.kwarg is not None else "kwargs"))
    return "(" + ", ".join(parts) + ")"


def stub_signatures(path: Path = STUB, names: tuple[str, ...] = SIGNED) -> dict[str, str]:
    """{name: text signature} of each of `names`: a function's parameters, or a class's
    constructor's (``__new__`` or ``__init__``) without its first."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: dict[str, str] = {}
    for node in tree.body:
        if not isinstance(node, (ast.FunctionDef, ast.ClassDef)) or node.name not in names:
            continue
        if isinstance(node, ast.FunctionDef):
            found[node.name] = _parameters(node, drop_first=False)
        elif isinstance(node, ast.ClassDef):
            for member in node.body:
                if isinstance(member, ast.FunctionDef) and member.name in CONSTRUCTORS:
                    found[node.name] = _parameters(member, drop_first=True)
                    break
    missing = sorted(set(names) - set(found))
    if missing:
        raise SystemExit(f"{path}: no function or constructor for {missing}")
    return found


def rust_str(text: str) -> str:
    """`text` as a Rust raw string literal with enough `#` to hold it."""
    hashes = "#"
    while f'"{hashes}' in text:
        hashes += "#"
    return f'r{hashes}"{text}"{hashes}'


def render(docs: dict[str, str], signatures: dict[str, str] | None = None) -> str:
    """The text of ``docs.rs``: each docstring, after its text signature where `signatures`
    has one."""
    signatures = {} if signatures is None else signatures
    lines = [
        "// @generated by tools/stub_docs.py from python/phri/_core.pyi: do not edit by hand;",
        "// edit the stub's docstring and run `python tools/stub_docs.py`.",
        "",
        "//! The docstrings of `phri._core`, one arm per documented name, taken by the items as",
        "//! `#[doc = doc!(Name)]` or `#[doc = doc!(Class.method)]`.",
        "",
        "macro_rules! doc {",
    ]
    for name, doc in docs.items():
        pattern = " . ".join(name.split("."))
        if name in signatures:
            doc = f"{name}{signatures[name]}\n--\n\n{doc}"
        lines.append(f"    ({pattern}) => {{")
        lines.append(f"        {rust_str(doc)}")
        lines.append("    };")
    lines.append("}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="fail when docs.rs is stale")
    args = parser.parse_args(argv)
    text = render(stub_docs(), stub_signatures())
    current = OUT.read_text(encoding="utf-8") if OUT.exists() else ""
    if args.check:
        if current != text:
            print(
                f"{OUT.relative_to(ROOT)} is stale: run python tools/stub_docs.py", file=sys.stderr
            )
            return 1
        return 0
    if current != text:
        OUT.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
