"""The `phri` command line: bad input gives one clear line and a non-zero exit (no traceback),
the experiment and plot commands write their files, `import phri` stays light."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from phri import cli


def run_main(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        code = cli.main(list(argv))
    except SystemExit as exc:  # argparse errors and --help
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_error_line(err: str, *words: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert "error" in lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])


# ==================================================================================== bad input
@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["experiment", "3"], ["unknown experiment", "'3'"]),
        (["experiment", "one"], ["unknown experiment"]),
        (["experiment", "1", "--force", "-3"], ["--force", "(0, 100] N"]),
        (["experiment", "1", "--force", "abc"], ["--force", "number"]),
        (["experiment", "2", "--force", "500"], ["--force", "100] N"]),
        (["experiment", "1", "--contact-distance", "0.5"], ["--contact-distance", "(0, 0.4] m"]),
        (["experiment", "1", "--contact-distance", "-0.1"], ["--contact-distance"]),
        (["experiment", "1", "--residual", "both"], ["--residual"]),
        (["experiment", "1", "--kc", "3"], ["--kc"]),
        (["frobnicate"], ["frobnicate"]),
        (["plot", "missing.npz", "--out", "x"], ["missing.npz", "no such log file"]),
        (["sweep", "--n", "2", "--out", "sweep.csv"], ["--out", "SQLite", "sweep.db"]),
        (["sweep", "--n", "2", "--out", "runs.Parquet"], ["--out", "SQLite", "runs.db"]),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_main(capsys, *argv)
    assert code == 2
    assert_one_error_line(err, *words)


def test_unwritable_out_is_refused_before_running(capsys, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    for out in (blocker, blocker / "sub"):
        code, _, err = run_main(capsys, "reproduce", "--quick", "--out", str(out))
        assert code != 0
        assert_one_error_line(err, str(blocker))


def test_bad_log_file_is_one_line_and_exit_2(capsys, tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"this is not a zip file")
    code, _, err = run_main(capsys, "plot", str(bad), "--out", str(tmp_path / "o"))
    assert code == 2
    assert_one_error_line(err, "bad.npz")


def test_installed_command_prints_no_traceback(tmp_path):
    """Through a real process: the error line, exit status 2, nothing else on stderr."""
    proc = subprocess.run(
        [sys.executable, "-m", "phri", "experiment", "1", "--contact-distance", "0.45"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert proc.returncode == 2
    assert_one_error_line(proc.stderr, "--contact-distance")


# ========================================================================================== help
def test_help_is_there_for_a_newcomer(capsys):
    code, out, _ = run_main(capsys, "--help")
    assert code == 0
    assert "reproduce" in out and "experiment" in out and "plot" in out
    code, out, _ = run_main(capsys, "reproduce", "--help")
    assert code == 0 and "--quick" in out and "report.html" in out
    code, out, _ = run_main(capsys, "experiment", "--help")
    assert code == 0 and "--contact-distance" in out and "--residual" in out


def test_version_is_the_package_version(capsys):
    import phri

    code, out, _ = run_main(capsys, "--version")
    assert code == 0
    assert out.strip() == f"phri {phri.__version__}"
    assert phri.__version__.count(".") == 2  # MAJOR.MINOR.PATCH, from Cargo via maturin
    proc = subprocess.run(
        [sys.executable, "-m", "phri", "--version"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0 and proc.stdout.strip() == f"phri {phri.__version__}"


def test_no_command_prints_help_and_fails(capsys):
    code, _, err = run_main(capsys)
    assert code == 2
    assert "reproduce" in err


def test_every_command_is_registered():
    """One parser for the experiment and the safety commands."""
    parser = cli.build_parser()
    for command in ("reproduce", "experiment", "plot", "collide", "sweep"):
        args = [command, "1"] if command == "experiment" else [command]
        if command == "plot":
            args += ["x.npz", "--out", "o"]
        assert parser.parse_args(args).command == command


def test_import_phri_is_light():
    code = (
        "import sys, phri, phri.cli; "
        "print('pymunk' in sys.modules, 'matplotlib' in sys.modules, 'phri.sim' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["False", "False", "False"], out.stdout + out.stderr


# ================================================================================= real commands
@pytest.mark.slow
def test_experiment_1_then_plot_its_log(capsys, tmp_path):
    out = tmp_path / "e1"
    code, stdout, err = run_main(
        capsys,
        "experiment",
        "1",
        "--setup",
        "clean",
        "--out",
        str(out),
        "--calibration",
        "3",
        "--hold",
        "1.5",
        "--force",
        "12",
    )
    assert code == 0, err
    assert "Traceback" not in err
    assert "error-based" in stdout and "K_I=200" in stdout
    log = out / "experiment1_clean.npz"
    assert log.is_file() and (out / "metrics.json").is_file()
    assert len(list(out.glob("fig*.png"))) == 7
    code, stdout, err = run_main(capsys, "plot", str(log), "--out", str(tmp_path / "p"))
    assert code == 0, err
    assert len(list((tmp_path / "p").glob("fig*.png"))) == 7


@pytest.mark.slow
def test_experiment_2_momentum(capsys, tmp_path):
    out = tmp_path / "e2"
    code, stdout, err = run_main(
        capsys,
        "experiment",
        "2",
        "--residual",
        "momentum",
        "--out",
        str(out),
        "--calibration",
        "3",
        "--hold",
        "2",
    )
    assert code == 0, err
    assert "assigned compliance" in stdout
    assert (out / "experiment2_clean_momentum.npz").is_file()
    assert len(list(out.glob("fig*.png"))) == 4


@pytest.mark.slow
def test_plot_any_sim_log(capsys, tmp_path):
    from phri import sim

    log = sim.run(sim.held_contact(force=8.0, hold_time=0.3, duration=2.0), progress=False)
    path = log.save(tmp_path / "plain.npz")
    code, _, err = run_main(capsys, "plot", str(path), "--out", str(tmp_path / "p"))
    assert code == 0, err
    pngs = sorted((tmp_path / "p").glob("*.png"))
    assert [p.name for p in pngs] == [
        "plain_contact.png",
        "plain_joint_errors.png",
        "plain_residuals.png",
    ]
    assert np.all([p.stat().st_size > 10_000 for p in pngs])


@pytest.mark.parametrize(("target", "module"), [("run.parquet", "pyarrow"), ("run_bag", "rosbags")])
def test_sim_export_names_the_missing_extra_before_running(
    capsys, tmp_path, monkeypatch, target, module
):
    """Without the io extra's library, `sim export` refuses the output in one line that names
    --to, the library and how to install it, before it runs the scenario; nothing is written."""
    import time

    monkeypatch.setitem(sys.modules, module, None)  # `import module` now fails, as if absent
    t0 = time.perf_counter()
    code, _, err = run_main(capsys, "sim", "export", "held-contact", "--to", str(tmp_path / target))
    assert code == 2
    assert_one_error_line(err, "--to", module, "io extra", ".[io]")
    assert time.perf_counter() - t0 < 1.0  # refused up front: the run takes seconds
    assert not (tmp_path / target).exists()


def test_an_error_without_a_message_still_says_what_it_was(capsys, monkeypatch):
    parser = cli.build_parser()
    args = parser.parse_args(["plot", "x.npz", "--out", "o"])

    def fail(_args):
        raise OSError()

    args.func = fail
    monkeypatch.setattr(parser, "parse_args", lambda argv: args)
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    code, _, err = run_main(capsys, "plot", "x.npz", "--out", "o")
    assert code == 1
    assert err.strip() == "phri: error: OSError"
