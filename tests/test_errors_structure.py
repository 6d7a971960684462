"""Errors with structure: the tree and its standard mixins, the attributes (`arg`, `index`,
`field`, `value`, `file`) set by the compiled core and by the package's readers, and the command
line blaming an option from those attributes alone."""

from __future__ import annotations

import math
import pickle

import numpy as np
import phri
import phri._core as core
import pytest
from phri import cli
from phri.cli.args import blame
from phri.sim import Scenario

ARM = phri.PlanarArm.default()


def test_the_tree_keeps_its_shape_and_gains_the_standard_mixins():
    for cls in (phri.ShapeError, phri.DomainError, phri.StabilityError, phri.SingularityError):
        assert cls.__bases__ == (phri.PhriError,)
    assert issubclass(phri.PhriError, ValueError)
    assert issubclass(phri.PhriTypeError, phri.PhriError)
    assert issubclass(phri.PhriTypeError, TypeError)
    assert issubclass(phri.PhriFileNotFoundError, phri.PhriError)
    assert issubclass(phri.PhriFileNotFoundError, FileNotFoundError)
    # One set of classes: the compiled core raises the package's.
    for name in ("PhriError", "ShapeError", "DomainError", "PhriTypeError"):
        assert getattr(core, name) is getattr(phri, name)
        assert getattr(phri, name).__module__ == "phri"


def _caught(call):
    with pytest.raises(ValueError) as info:  # every PhriError is a ValueError
        call()
    return info.value


def test_core_errors_carry_the_argument_the_index_and_the_value():
    exc = _caught(lambda: phri.PlanarArm([1, 1], [1, -1], [0.5, 0.5], [0.1, 0.1]))
    assert type(exc) is phri.DomainError
    assert (exc.arg, exc.index, exc.value) == ("masses", 1, -1.0)
    assert exc.field is None and exc.file is None
    assert str(exc) == "masses[1]: must be > 0, got -1.0"

    exc = _caught(lambda: ARM.mass_matrix([0.0, 0.0, 0.0]))
    assert type(exc) is phri.ShapeError
    assert (exc.arg, exc.index, exc.value) == ("q", None, None)

    exc = _caught(lambda: ARM.point_jacobian([0.0, 0.0], 5, 0.1))
    assert type(exc) is phri.DomainError
    assert (exc.arg, exc.value) == ("link", 5.0)

    tau = np.zeros((20, 2))
    tau[7, 1] = math.nan
    exc = _caught(lambda: phri.Plant(ARM).run(tau))
    assert (exc.arg, exc.index) == ("tau", 7)

    exc = _caught(lambda: phri.Controller(ARM, residual="momentum", reaction="strategy", kc=1e6))
    assert type(exc) is phri.StabilityError
    assert exc.arg == "kc"


def test_binding_checks_name_the_argument():
    exc = _caught(lambda: phri.CollisionDetector(1.0, norm_release=0.5))
    assert exc.arg == "norm_release"
    exc = _caught(lambda: phri.JointFriction(viscous=1.0, coulomb=0.5))
    assert exc.arg == "n"
    exc = _caught(lambda: phri.Plant(ARM).step([0.0, 0.0], force=[1.0, 0.0]))
    assert exc.arg == "force"
    exc = _caught(lambda: phri.CollisionDetector(1.0).update([]))
    assert (type(exc), exc.arg) == (phri.ShapeError, "r")


def test_unknown_keywords_and_wrong_types_are_type_errors_naming_the_argument():
    with pytest.raises(TypeError) as info:
        phri.Controller(ARM, observer_gian=50.0)
    assert type(info.value) is phri.PhriTypeError
    assert info.value.arg == "observer_gian"
    assert isinstance(info.value, ValueError)

    ctl = phri.Controller(ARM)
    with pytest.raises(phri.PhriTypeError) as info:
        ctl.step_scalars(0.0, 0.0, 0.0, 0.0, q=1)
    assert info.value.arg == "q"

    with pytest.raises(phri.PhriTypeError) as info:
        ARM.mass_matrix("two angles")
    assert info.value.arg == "q"

    with pytest.raises(phri.PhriTypeError) as info:
        phri.Controller("not an arm")
    assert info.value.arg == "arm"


def test_scenario_errors_name_the_field_the_value_and_the_file(tmp_path):
    exc = _caught(lambda: Scenario.from_toml("[controller]\nobserver_gain = -1\n"))
    assert (exc.field, exc.value, exc.file) == ("controller.observer_gain", -1.0, None)

    path = tmp_path / "bad.toml"
    path.write_text("[world]\nsubsteps = 0\n")
    exc = _caught(lambda: Scenario.from_toml(path))
    assert exc.field == "world.substeps"
    assert exc.file == str(path)
    assert str(exc).startswith(f"{path}: world.substeps: ")


def test_a_missing_file_is_a_file_not_found_error(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(FileNotFoundError) as info:
        Scenario.from_toml(missing)
    exc = info.value
    assert type(exc) is phri.PhriFileNotFoundError
    assert exc.file == exc.filename == str(missing)
    assert str(exc).startswith(f"{missing}: ")  # the message, not OSError's "[Errno …]"

    with pytest.raises(phri.PhriFileNotFoundError) as info:
        phri.io.load(tmp_path / "none.npz")
    assert info.value.file == str(tmp_path / "none.npz")

    # A directory where a file is expected exists: not a FileNotFoundError.
    with pytest.raises(phri.PhriError) as info:
        phri.io.load(tmp_path)
    assert not isinstance(info.value, FileNotFoundError)


def test_attributes_survive_pickling_and_restating():
    exc = phri.DomainError("masses[1]: bad", arg="masses", index=1, value=-1.0, file="r.toml")
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is phri.DomainError
    assert (back.arg, back.index, back.value, back.file, str(back)) == (
        "masses",
        1,
        -1.0,
        "r.toml",
        "masses[1]: bad",
    )
    again = exc.restated("context: masses[1]: bad")
    assert type(again) is phri.DomainError and again.arg == "masses"
    placed = phri.PhriError("world.dt: bad", field="world.dt").in_file("s.toml")
    assert (str(placed), placed.field, placed.file) == (
        "s.toml: world.dt: bad",
        "world.dt",
        "s.toml",
    )


def test_blame_reads_the_attributes_never_the_text():
    options = {"observer_gain": "--observer-gain", "kc": "--kc"}
    by_field = phri.PhriError(
        "controller.observer_gain: must be > 0", field="controller.observer_gain"
    )
    assert blame(by_field, options) == "--observer-gain: must be > 0"
    by_arg = phri.DomainError("kc[1]: must be > 0, got -1.0", arg="kc", index=1)
    assert blame(by_arg, options) == "--kc: must be > 0, got -1.0"
    # Context before the blamed name: the option is put in front.
    wrapped = by_arg.restated("with the defaults: kc[1]: must be > 0")
    assert blame(wrapped, options) == "--kc: with the defaults: kc[1]: must be > 0"
    # A message that starts like a field but carries no attribute blames nothing.
    assert blame(phri.PhriError("observer_gain: must be > 0"), options) is None
    assert blame(ValueError("kc: bad"), options) is None


def _run(capsys, *argv: str) -> tuple[int, str]:
    try:
        code = cli.main(list(argv))
    except SystemExit as exc:
        code = int(exc.code or 0)
    _, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip() and "\r" not in ln and "%|" not in ln]
    assert len(lines) == 1, err
    return code, lines[0]


def test_the_command_line_names_the_option_the_library_refused(capsys, tmp_path):
    db = tmp_path / "ct.db"
    argv = ["sweep", "--n", "4", "--quick", "--contact-threshold", "100", "100", "--out", str(db)]
    code, line = _run(capsys, *argv)
    assert code == 2
    assert line.startswith("phri sweep: error: --contact-threshold")
    assert list(tmp_path.iterdir()) == []


def test_the_command_line_names_a_missing_file(capsys, tmp_path):
    missing = tmp_path / "missing.npz"
    code, line = _run(capsys, "plot", str(missing), "--out", str(tmp_path / "figs"))
    assert code == 2
    assert str(missing) in line and "Traceback" not in line
