"""tools/check_layers.py: the repository has no import circle, and a made-up one is refused."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def layers():
    spec = importlib.util.spec_from_file_location("check_layers", ROOT / "tools/check_layers.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["check_layers"] = module
    spec.loader.exec_module(module)
    return module


def write(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root


def test_repository_has_no_circle(layers):
    assert layers.main([]) == 0


def test_core_layers_as_documented(layers):
    graph = layers.rust_graph(ROOT / "crates/phri-core/src")
    assert graph["defaults"] == {} and graph["error"] == {}
    assert set(graph["model"]) <= {"defaults", "error"}
    assert "control" not in graph["residuals"] and "controller" not in graph["control"]


def test_rust_circle_is_named(layers, tmp_path, capsys):
    src = write(
        tmp_path / "src",
        {
            "lib.rs": "mod a;\nmod b;\n",
            # A doc link is not an import; the `use` below it is.
            "a/mod.rs": "//! See [`crate::b::X`].\nuse crate::b::X;\n",
            "a/inner.rs": "use super::super::c::Z;\n",
            "b.rs": "pub(crate) use crate::{c::Y, error};\n",
            "c.rs": "use crate::a::W;\n",
            "error.rs": "",
        },
    )
    graph = layers.rust_graph(src)
    assert graph["a"] == {"b": "a/mod.rs:2", "c": "a/inner.rs:1"}
    assert set(graph["b"]) == {"c", "error"}
    problems = layers.check(src, None)
    assert len(problems) == 1
    assert "3 modules (a, b, c)" in problems[0] and "e.g. a → c → a" in problems[0]
    assert layers.main(["--rust", str(src), "--python", str(ROOT / "python/phri")]) == 1
    assert "a → c (a/inner.rs:1); c → a (c.rs:1)" in capsys.readouterr().err


def test_rust_facade_resolves_to_the_defining_module(layers, tmp_path):
    src = write(
        tmp_path / "src",
        {
            "lib.rs": "pub mod defaults {\n    pub use crate::options::{Options, resolve};\n}\n",
            "defaults.rs": "pub const DT: f64 = 1e-3;\n",
            "options.rs": "use crate::defaults::DT;\nuse crate::model::M;\n",
            "model.rs": "use crate::defaults::Options;\n",
        },
    )
    graph = layers.rust_graph(src)
    assert graph["model"] == {"options": "model.rs:1"}
    assert layers.cycles(graph) == [["model", "options"]]


def test_python_circle_and_upward_import(layers, tmp_path):
    pkg = write(
        tmp_path / "phri",
        {
            "__init__.py": "from phri._core import Arm\n",
            "_core.pyi": "",
            "sim/__init__.py": "from phri import Arm\nfrom .loop import run\n",
            "sim/loop.py": "def run():\n    from ..report import draw\n",
            "report/__init__.py": "import phri.sim.loop\n",
            "io/__init__.py": (
                "from typing import TYPE_CHECKING\n"
                "if TYPE_CHECKING:\n    from phri.cli import main\n"
                "from phri import sim\n"
            ),
            "cli/__init__.py": "",
        },
    )
    graph = layers.python_graph(pkg)
    assert graph["sim"] == {"core": "sim/__init__.py:1", "report": "sim/loop.py:2"}
    assert graph["io"] == {"sim": "io/__init__.py:4"}  # not cli: a type-checking import
    problems = layers.check(None, pkg)
    circles = [p for p in problems if "import circle" in p]
    assert len(circles) == 1 and "(report, sim)" in circles[0]
    assert any("upward import sim → report (sim/loop.py:2)" in p for p in problems)
    # io → sim is an upward arrow like the other: refused, naming where it is.
    assert any("upward import io → sim (io/__init__.py:4)" in p for p in problems)


def test_no_named_exceptions_remain(layers):
    assert layers.ALLOWED == {}
