"""The timings the README, the documentation and the CLI help quote agree with the one file that
records them, docs/measurements.toml: every recorded quote is on its page and matches the
measured value, and the scanned pages quote no timing the file does not list. Also: the docs'
commands agree with the CLI (the sweep's --out is a database, the extras are all listed)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MEASUREMENTS = ROOT / "docs" / "measurements.toml"

NUMBER = re.compile(r"\d[\d,]*(?:\.\d+)?")
# What a timing looks like on a page: ns and µs figures (single, "a / b" or "a–b"), speeds
# relative to real time, and approximate seconds or minutes ("~20 s", "about 30 s", "under 2
# minutes", "about a minute"). Exact seconds are left alone: on these pages they are simulated
# times (a push at t = 0.5 s), not how long something takes.
TIMING = re.compile(
    r"\d[\d.,]*(?:\s?[–/]\s?\d[\d.,]*)?\s?(?:ns|µs)\b"
    r"|\d[\d,.]*× real time"
    r"|(?:~|about |under )(?:\d[\d.,]*(?:–\d[\d.,]*)?|an?|one|two|three|half a)\s?"
    r"(?:s|seconds?|min|minutes?)\b"
)


def _load() -> dict:
    with MEASUREMENTS.open("rb") as f:
        return tomllib.load(f)


def _numbers(text: str) -> list[float]:
    return [float(n.replace(",", "")) for n in NUMBER.findall(text)]


def _decimals(text_number: str) -> int:
    return len(text_number.split(".")[1]) if "." in text_number else 0


def quote_agrees(text: str, values: list[float]) -> str | None:
    """None when the quoted `text` states `values`; otherwise why not.

    Exact figures must equal the value to the digits shown; "~" and "about" figures must be
    within 30 % of it; "under X" must bound it; a range "a–b" of one value must contain it.
    """
    raw = NUMBER.findall(text)
    numbers = _numbers(text)
    if not numbers:
        return f"{text!r} quotes no number"
    approximate = text.lstrip().startswith(("~", "about ")) or "~" in text
    bound = text.lstrip().startswith("under ")
    if len(values) == 1 and len(numbers) == 2 and "–" in text:
        lo, hi = numbers
        return None if lo <= values[0] <= hi else f"{values[0]} is outside {text!r}"
    if len(numbers) != len(values):
        return f"{text!r} quotes {len(numbers)} numbers for {len(values)} values"
    for shown, n, v in zip(raw, numbers, values, strict=True):
        if bound:
            ok = v <= n
        elif approximate:
            ok = abs(v - n) <= 0.3 * n
        else:
            ok = abs(v - n) <= 0.5 * 10 ** -_decimals(shown) + 1e-9
        if not ok:
            return f"{text!r} does not state the measured {v}"
    return None


def test_every_quote_is_on_its_page_and_states_the_value():
    data = _load()
    problems = []
    for m in data["measurement"]:
        assert {"name", "what", "how", "unit", "value", "quotes"} <= set(m), m
        for q in m["quotes"]:
            page = (ROOT / q["file"]).read_text(encoding="utf-8")
            if q["text"] not in page:
                problems.append(f"{q['file']}: no {q['text']!r} ({m['name']})")
            why = quote_agrees(q["text"], m["value"])
            if why:
                problems.append(f"{q['file']}: {why} ({m['name']}: {m['value']} {m['unit']})")
    assert not problems, "\n".join(problems)


def test_scanned_pages_quote_only_recorded_timings():
    data = _load()
    recorded: dict[str, list[str]] = {}
    for m in data["measurement"]:
        for q in m["quotes"]:
            recorded.setdefault(q["file"], []).append(q["text"])
    problems = []
    for name in data["scanned"]:
        page = (ROOT / name).read_text(encoding="utf-8")
        for match in TIMING.finditer(page):
            found = match.group(0).strip()
            if not any(found in text for text in recorded.get(name, [])):
                line = page.count("\n", 0, match.start()) + 1
                problems.append(f"{name}:{line}: {found!r} is not in docs/measurements.toml")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize(
    ("text", "values", "agrees"),
    [
        ("91 ns", [91], True),
        ("91 ns", [92], False),
        ("103 ns", [102.6], True),
        ("102.6 ns", [102.6], True),
        ("102.6 ns", [102.7], False),
        ("~20 s", [19.5], True),
        ("~20 s", [40], False),
        ("about 4–5 minutes on two cores", [4.5], True),
        ("about 4–5 minutes on two cores", [6], False),
        ("243 / 298 ns", [243, 298], True),
        ("243 / 298 ns", [243, 290], False),
        ("1,270× real time", [1270], True),
        ("under 2 minutes", [1.5], True),
        ("under 2 minutes", [3], False),
    ],
)
def test_the_agreement_rule(text, values, agrees):
    assert (quote_agrees(text, values) is None) == agrees


def test_the_scanner_sees_a_drifted_figure(tmp_path):
    """A figure changed on a page is an unrecorded timing: the scan reports it."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "| 91 ns |" in readme
    drifted = readme.replace("| 91 ns |", "| 89 ns |")
    found = {m.group(0) for m in TIMING.finditer(drifted)}
    assert "89 ns" in found
    assert {m.group(0) for m in TIMING.finditer("builds (about a minute) and")} == {
        "about a minute"
    }


# ---- commands in the docs that the CLI must accept as written ------------------------------------


def test_docs_name_the_sweep_store_as_a_database():
    """`phri sweep --out` is an SQLite database (the CLI refuses .csv and .parquet)."""
    pattern = re.compile(r"phri sweep [^`\n]*--out\s+(\S+)")
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    seen = 0
    for page in pages:
        for m in pattern.finditer(page.read_text(encoding="utf-8")):
            seen += 1
            out = m.group(1).rstrip("`'\").,;")
            assert out.endswith(".db"), f"{page.name}: phri sweep --out {out}"
    assert seen >= 2


def test_install_page_lists_every_extra():
    with (ROOT / "pyproject.toml").open("rb") as f:
        extras = tomllib.load(f)["project"]["optional-dependencies"]
    page = (ROOT / "docs" / "install.md").read_text(encoding="utf-8")
    table = page[page.index("## Extras") :]
    for name, deps in extras.items():
        assert f"| `{name}` |" in table, name
        row = next(line for line in table.splitlines() if line.startswith(f"| `{name}` |"))
        for dep in deps:
            base = re.split(r"[\[<>=!~ ]", dep, maxsplit=1)[0]
            assert base in row, f"extra {name}: {base} is not in its row"
