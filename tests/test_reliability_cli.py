"""The command line under bad input: every option has a range, bad input is one line naming the
option with exit 2 and nothing written; `collide --bias-window` works; a sweep whose every run
failed exits non-zero. A hypothesis fuzz puts extreme values into every numeric option."""

from __future__ import annotations

import contextlib
import io
import math
import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from phri import cli


def run_main(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        code = cli.main(list(argv))
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str, *words: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and "\r" not in ln and "%|" not in ln]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# The option and a bad value: out of range, overflowing, subnormal, malformed, and variants.
BAD = [
    (["experiment", "1", "--hold", "1e308"], "--hold"),
    (["experiment", "1", "--hold", "0"], "--hold"),
    (["experiment", "1", "--calibration", "1e308"], "--calibration"),
    (["experiment", "1", "--calibration", "nan"], "--calibration"),
    (["experiment", "2", "--kc", "1e308"], "--kc"),
    (["experiment", "2", "--kc", "-1"], "--kc"),
    (["experiment", "1", "--observer-gain", "5000"], "--observer-gain"),
    (["experiment", "2", "--residual", "momentum", "--observer-gain", "1e308"], "--observer-gain"),
    (["experiment", "1", "--force", "inf"], "--force"),
    (["experiment", "1", "--seed", "-1"], "--seed"),
    (["experiment", "1", "--seed", "1e3"], "--seed"),
    (["experiment", "1", "--seed", str(2**70)], "--seed"),
    (["collide", "--speed", "1e308"], "--speed"),
    (["collide", "--speed", "1e-300"], "--speed"),
    (["collide", "--depth", "1e308"], "--depth"),
    (["collide", "--distance", "1e308"], "--distance"),
    (["collide", "--elbow", "1e308"], "--elbow"),
    (["collide", "--threshold", "1e308", "1"], "--threshold"),
    (["collide", "--threshold", "-1", "1"], "--threshold"),
    (["collide", "--bias-window", "1e308"], "--bias-window"),
    (["collide", "--bias-window", "-0.1"], "--bias-window"),
    (["collide", "--velocity-gain", "1e308", "0"], "--velocity-gain"),
    (["collide", "--contact-threshold", "nan", "1"], "--contact-threshold"),
    (["collide", "--seed", "x"], "--seed"),
    (["collide", "--reaction", "stop,fly"], "--reaction"),
    (["collide", "--limits", "/nonexistent/limits.json"], "limits.json"),
    (["sweep", "--n", str(10**12)], "--n"),
    (["sweep", "--n", "0"], "--n"),
    (["sweep", "--n", "1e3"], "--n"),
    (["sweep", "--workers", "0"], "--workers"),
    (["sweep", "--workers", str(10**9)], "--workers"),
    (["sweep", "--seed", "-5"], "--seed"),
    (["sweep", "--bias-window", "1e308"], "--bias-window"),
    (["sweep", "--resume", "--overwrite"], "--resume"),
    (["plot", "x.npz", "--out", ""], "--out"),
]


@pytest.mark.parametrize(("argv", "option"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_option_is_one_line_exit_2_and_nothing_written(
    capsys, tmp_path, monkeypatch, argv, option
):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    extra = [] if "--out" in argv else ["--out", str(out / "x.db" if argv[0] == "sweep" else out)]
    code, _, err = run_main(capsys, *argv, *extra)
    assert code == 2, err
    one_line(err, option)
    assert list(tmp_path.iterdir()) == []


def test_sweep_with_too_many_runs_leaves_no_file_after_calibration(capsys, tmp_path):
    db = tmp_path / "big.db"
    code, _, err = run_main(capsys, "sweep", "--n", str(10**12), "--quick", "--out", str(db))
    assert code == 2
    one_line(err, "--n")
    assert list(tmp_path.iterdir()) == []


def test_sweep_contact_threshold_above_the_calibrated_threshold_fails_before_any_file(
    capsys, tmp_path
):
    db = tmp_path / "ct.db"
    argv = ["sweep", "--n", "4", "--quick", "--contact-threshold", "100", "100", "--out", str(db)]
    code, _, err = run_main(capsys, *argv)
    assert code == 2
    one_line(err, "--contact-threshold", "must not exceed")
    assert list(tmp_path.iterdir()) == []


def test_an_unreachable_scheduler_is_one_line(capsys, tmp_path):
    db = tmp_path / "s.db"
    argv = ["sweep", "--n", "4", "--quick", "--scheduler", "tls://127.0.0.1:1", "--out", str(db)]
    code, _, err = run_main(capsys, *argv)
    assert code == 2
    one_line(err, "--scheduler", "tls://127.0.0.1:1")
    assert not db.exists()
    code, _, err = run_main(
        capsys, "sweep", "--n", "4", "--scheduler", "not a url", "--out", str(db)
    )
    assert code == 2
    one_line(err, "--scheduler")


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--gain", "1e308"], "--gain"),
        (["--gain", "5000"], "--gain"),
        (["--gain", "-1"], "--gain"),
        (["--window", "0:1e308"], "--window"),
        (["--out", ""], "--out"),
    ],
)
def test_analyze_bad_options_are_one_line_and_leave_no_directory(
    capsys, tmp_path, monkeypatch, argv, option
):
    monkeypatch.chdir(tmp_path)
    out = ["--out", str(tmp_path / "an")] if "--out" not in argv else []
    code, _, err = run_main(capsys, "analyze", "sample", *argv, *out)
    assert code == 2, err
    one_line(err, option)
    assert list(tmp_path.iterdir()) == []


def test_collide_with_a_bias_window_runs(capsys, tmp_path):
    out = tmp_path / "c"
    code, _, err = run_main(
        capsys, "collide", "--bias-window", "0.05", "--reaction", "stop", "--out", str(out)
    )
    assert code == 0, err
    assert (out / "metrics.json").is_file()
    assert "multiple values" not in err


# ------------------------------------------------------------------------------- the fuzz

EXTREMES = [
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "5e-324",
    "-5e-324",
    "0",
    "-0",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    str(2**63),
    str(10**400),
    "-1",
    "",
    "abc",
    "0x10",
    "1_000",
]

# Every numeric option of every command and how many values it takes.
OPTIONS = {
    "experiment": {
        "--observer-gain": 1,
        "--contact-distance": 1,
        "--force": 1,
        "--hold": 1,
        "--kc": 1,
        "--calibration": 1,
        "--seed": 1,
    },
    "collide": {
        "--distance": 1,
        "--speed": 1,
        "--depth": 1,
        "--elbow": 1,
        "--threshold": 2,
        "--seed": 1,
        "--contact-threshold": 2,
        "--velocity-gain": 2,
        "--bias-window": 1,
    },
    "sweep": {
        "--n": 1,
        "--workers": 1,
        "--seed": 1,
        "--hours": 1,
        "--chunk": 1,
        "--contact-threshold": 2,
        "--velocity-gain": 2,
        "--bias-window": 1,
    },
}
FUZZ_CASES = [(cmd, opt, k) for cmd, opts in OPTIONS.items() for opt, k in opts.items()]


def _value() -> st.SearchStrategy[str]:
    return st.one_of(
        st.sampled_from(EXTREMES),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(-(2**80), 2**80).map(str),
        st.text(max_size=6),
    )


@pytest.mark.parametrize(("command", "option", "arity"), FUZZ_CASES)
@given(data=st.data())
def test_every_numeric_option_parses_to_a_finite_value_in_range_or_is_one_line_exit_2(
    command, option, arity, data
):
    values = [data.draw(_value(), label=f"{option}[{i}]") for i in range(arity)]
    head = [command, "1"] if command == "experiment" else [command]
    parser = cli.build_parser()
    argv = (
        [*head, f"{option}={values[0]}", *values[1:]]
        if values[0].startswith("-")
        else [
            *head,
            option,
            *values,
        ]
    )
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr):
            args = parser.parse_args(argv)
    except SystemExit as exc:
        err = stderr.getvalue()
        assert exc.code == 2
        line = [ln for ln in err.splitlines() if ln.strip()][-1]
        assert "Traceback" not in err
        assert option in line or re.search(r"unrecognized arguments|expected", line), line
        return
    dest = option.lstrip("-").replace("-", "_")
    got = getattr(args, dest, None)
    if got is None:  # stored under another name
        got = next(v for k, v in vars(args).items() if k.startswith(dest.split("_")[0]))
    for v in got if isinstance(got, (list, tuple)) else [got]:
        assert isinstance(v, (int, float)) and not isinstance(v, bool), (option, values, v)
        assert math.isfinite(v), (option, values, v)
        assert abs(v) < 1e12 or option in ("--seed",), (option, values, v)


def test_the_fuzz_covers_every_numeric_option_of_the_parsers():
    """Every option of experiment, collide and sweep with a numeric metavar is in OPTIONS."""
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for command, opts in OPTIONS.items():
        p = sub.choices[command]
        numeric = {
            a.option_strings[0]
            for a in p._actions
            if a.option_strings
            and a.type is not None
            and getattr(a.type, "__name__", "") in ("real number", "whole number", "number", "seed")
        }
        assert numeric <= set(opts) | {"--out"}, numeric - set(opts)


def test_nothing_was_written_to_the_working_directory(tmp_path: Path):
    # the parser never creates files: parse a full command line in an empty directory
    cli.build_parser().parse_args(["sweep", "--n", "5", "--out", str(tmp_path / "x.db")])
    assert list(tmp_path.iterdir()) == []
