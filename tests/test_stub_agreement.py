"""The stub ``phri/_core.pyi`` and the built extension say the same: every docstring (the stub is
the source, ``tools/stub_docs.py`` writes the binding's copy) and every default of a signature
(real values, the core's own constants)."""

from __future__ import annotations

import importlib.util
import inspect
import pydoc
import sys
import types
from pathlib import Path

import phri
import phri._core as core
import pytest

ROOT = Path(__file__).resolve().parent.parent


def _tool():
    spec = importlib.util.spec_from_file_location("stub_docs", ROOT / "tools" / "stub_docs.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["stub_docs"] = module
    spec.loader.exec_module(module)
    return module


stub_docs = _tool()
STUB = stub_docs.stub_docs()

#: Member kinds whose docstring the binding writes (slot wrappers such as ``__repr__`` and the
#: inherited ``__new__`` carry CPython's own words).
_DOCUMENTED = (
    types.BuiltinFunctionType,
    types.MethodDescriptorType,
    types.GetSetDescriptorType,
    types.ClassMethodDescriptorType,
    staticmethod,
    classmethod,
)


def _runtime_names() -> dict[str, object]:
    """{dotted name: object} of every class and function the extension defines and of every
    method and property of its classes."""
    found: dict[str, object] = {}
    for name, obj in vars(core).items():
        if getattr(obj, "__module__", None) != "phri._core":
            continue
        if isinstance(obj, type):
            found[name] = obj
            for member, value in vars(obj).items():
                if member == "__new__" or not isinstance(value, _DOCUMENTED):
                    continue
                found[f"{name}.{member}"] = getattr(obj, member)
        elif callable(obj):
            found[name] = obj
    return found


RUNTIME = _runtime_names()


def _doc(obj: object) -> str | None:
    doc = obj.__doc__
    return inspect.cleandoc(doc) if doc else None


def test_the_generated_file_is_current():
    assert stub_docs.main(["--check"]) == 0


def test_every_runtime_docstring_is_the_stubs():
    differences = {
        name: (_doc(obj), STUB.get(name))
        for name, obj in RUNTIME.items()
        if _doc(obj) != STUB.get(name)
    }
    assert differences == {}
    # The comparison covers the whole surface: classes, methods, properties, functions.
    assert len(RUNTIME) > 200
    assert {"Controller", "Controller.release", "Controller.step_scalars", "simulate"} <= set(
        RUNTIME
    )


def test_every_stub_docstring_reaches_the_module():
    missing = sorted(set(STUB) - set(RUNTIME))
    assert missing == []


def test_help_documents_the_constructor():
    text = pydoc.render_doc(phri.PlanarArm, renderer=pydoc.plaintext)
    head = text.split("Methods defined here")[0]
    assert "Builds an arm from per-link parameters" in head
    assert "Create and return a new object" not in text
    assert phri.Controller.release.__doc__


@pytest.mark.parametrize("name", ["PlanarArm", "Plant", "Controller", "CollisionDetector"])
def test_every_constructor_points_to_the_class(name):
    cls = getattr(phri, name)
    assert f"Constructs a {name}" in cls.__dict__["__new__"].__doc__
    # Construction is the class's own: a subtype check and the arguments as before.
    with pytest.raises(TypeError, match="is not a subtype"):
        cls.__new__(int)
    assert isinstance(phri.Plant(phri.PlanarArm.default(), dt=0.002), phri.Plant)


def _signatures():
    for name, obj in RUNTIME.items():
        if not callable(obj) or name.endswith(("__eq__", "__reduce__")):
            continue
        try:
            yield name, inspect.signature(obj)
        except (TypeError, ValueError):
            continue


#: Parameters whose name is a core default's but whose default is another, on purpose:
#: ``max_stable_kc`` bounds the loop without a reaction filter unless one is given.
_OTHER_DEFAULT = {("max_stable_kc", "reaction_filter")}


def test_signatures_show_real_defaults():
    checked = 0
    for name, sig in _signatures():
        for param in sig.parameters.values():
            if param.default is inspect.Parameter.empty:
                continue
            assert param.default is not Ellipsis, f"{name}({param.name}=...)"
            if param.default is None:
                continue  # None: the value the docstring names (the object's own, the recommended)
            if param.name in core.DEFAULTS and (name, param.name) not in _OTHER_DEFAULT:
                want = core.DEFAULTS[param.name]
                assert param.default == want, f"{name}: {param.name}={param.default} != {want}"
                assert type(param.default) is type(want), (name, param.name)
                checked += 1
    # dt alone is a default of nine entries.
    assert checked >= 25


@pytest.mark.parametrize("name", stub_docs.SIGNED)
def test_text_signatures_are_written_from_the_stub(name):
    # The binding writes no text signature of its own for these: tools/stub_docs.py puts the
    # stub's parameters ahead of the docstring, where CPython reads them.
    obj = getattr(core, name)
    assert obj.__text_signature__ == stub_docs.stub_signatures()[name]
    assert not obj.__doc__.startswith(name)  # the signature is not left in the docstring


def test_controller_signature():
    sig = inspect.signature(phri.Controller)
    defaults = {p.name: p.default for p in sig.parameters.values()}
    assert defaults["dt"] == core.DEFAULTS["dt"] == 1e-3
    assert defaults["residual"] == "error"
    assert defaults["brake_rate"] == core.BRAKE_RATE
    assert defaults["kp"] is None  # None: the recommended gains (the docstring says which)


@pytest.mark.parametrize("name", ["Controller", "CollisionDetector", "Plant"])
def test_public_names_are_the_modules(name):
    assert getattr(phri, name) is getattr(core, name)


def test_simulate_wraps_the_binding_with_its_signature():
    # phri.simulate returns a Log; its arguments and real defaults are the binding's.
    assert phri.simulate is not core.simulate
    public, binding = inspect.signature(phri.simulate), inspect.signature(core.simulate)
    assert list(public.parameters.values()) == list(binding.parameters.values())
    assert public.parameters["t_on"].default == 0.0
    assert public.parameters["record"].default is True
