"""The timings the README, the documentation and the CLI help quote agree with the one file that
records them, docs/measurements.toml: every recorded quote is on its page and matches the
measured value, the scanned pages quote no timing the file does not list, and every page
(docs/performance.md, where the benchmark runs are, included) that states a recorded figure
has that place listed. Each check fails on a copy of the pages with one figure changed. Also:
the docs' commands agree with the CLI (the sweep's --out is a database, the extras are all
listed)."""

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


def _load(root: Path = ROOT) -> dict:
    with (root / "docs" / "measurements.toml").open("rb") as f:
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


def quote_problems(root: Path = ROOT) -> list[str]:
    """Recorded quotes missing from their page or not stating the measured value."""
    data = _load(root)
    problems = []
    for m in data["measurement"]:
        assert {"name", "what", "how", "unit", "value", "quotes"} <= set(m), m
        for q in m["quotes"]:
            page = (root / q["file"]).read_text(encoding="utf-8")
            if q["text"] not in page:
                problems.append(f"{q['file']}: no {q['text']!r} ({m['name']})")
            why = quote_agrees(q["text"], m["value"])
            if why:
                problems.append(f"{q['file']}: {why} ({m['name']}: {m['value']} {m['unit']})")
    return problems


def _listed(data: dict, *, unrelated: bool = False) -> dict[str, list[str]]:
    """Per page, the texts of its recorded quotes (and of its figures declared unrelated)."""
    out: dict[str, list[str]] = {}
    for m in data["measurement"]:
        for q in m["quotes"]:
            out.setdefault(q["file"], []).append(q["text"])
    for u in data.get("unrelated", []) if unrelated else []:
        out.setdefault(u["file"], []).append(u["text"])
    return out


def scan_problems(root: Path = ROOT) -> list[str]:
    """Timings on the scanned pages that docs/measurements.toml does not list."""
    data = _load(root)
    recorded = _listed(data)
    problems = []
    for name in data["scanned"]:
        page = (root / name).read_text(encoding="utf-8")
        for match in TIMING.finditer(page):
            found = match.group(0).strip()
            if not any(found in text for text in recorded.get(name, [])):
                line = page.count("\n", 0, match.start()) + 1
                problems.append(f"{name}:{line}: {found!r} is not in docs/measurements.toml")
    return problems


#: An exact per-call figure (ns or µs, one value or "a / b"), not part of a range.
EXACT = re.compile(r"(?<![\d.,–~])(\d[\d.,]*(?:\s?/\s?\d[\d.,]*)?)\s?(ns|µs)\b(?!\s?[–-]\s?\d)")


def pages(root: Path = ROOT) -> list[str]:
    """Every page a user reads: the READMEs, docs/*.md, the command line's help."""
    names = ["README.md", "crates/phri-c/README.md"]
    names += sorted(str(p.relative_to(root)) for p in (root / "docs").glob("*.md"))
    names += sorted(str(p.relative_to(root)) for p in (root / "python/phri/cli").glob("*.py"))
    return [n for n in names if (root / n).is_file()]


def coverage_problems(root: Path = ROOT) -> list[str]:
    """Exact ns/µs figures, on any page, equal to a recorded measurement's value but not in a
    quote listed for that page (nor declared unrelated there): a page quoting a measured
    figure must be listed, so that the figure is checked when it is measured again."""
    data = _load(root)
    listed = _listed(data, unrelated=True)
    by_value: dict[tuple[str, tuple[float, ...]], list[str]] = {}
    for m in data["measurement"]:
        if m["unit"] in ("ns", "µs"):
            by_value.setdefault((m["unit"], tuple(m["value"])), []).append(m["name"])
    problems = []
    for name in pages(root):
        page = (root / name).read_text(encoding="utf-8")
        for match in EXACT.finditer(page):
            before = page[max(0, match.start() - 6) : match.start()]
            if "~" in before or before.endswith(("about ", "under ")):
                continue
            found = match.group(0).strip()
            key = (match.group(2), tuple(_numbers(match.group(1))))
            names = [
                n
                for (unit, values), ns in by_value.items()
                for n in ns
                if unit == key[0] and quote_agrees(found, list(values)) is None
            ]
            if names and not any(found in text for text in listed.get(name, [])):
                line = page.count("\n", 0, match.start()) + 1
                problems.append(
                    f"{name}:{line}: {found!r} is the recorded {'/'.join(names)} but this "
                    "page is not among its quotes (list it, or under [[unrelated]])"
                )
    return problems


def test_every_quote_is_on_its_page_and_states_the_value():
    problems = quote_problems()
    assert not problems, "\n".join(problems)


def test_scanned_pages_quote_only_recorded_timings():
    problems = scan_problems()
    assert not problems, "\n".join(problems)


def test_every_page_stating_a_recorded_figure_is_listed():
    problems = coverage_problems()
    assert not problems, "\n".join(problems)
    listed = {q["file"] for m in _load()["measurement"] for q in m["quotes"]}
    assert "docs/performance.md" in listed


def _copy(tmp_path: Path) -> Path:
    import shutil

    for name in pages():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, tmp_path / name)
    shutil.copy(MEASUREMENTS, tmp_path / "docs" / "measurements.toml")
    return tmp_path


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.count(old) >= 1, old
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


def test_the_checks_fail_when_a_quoted_figure_changes(tmp_path):
    """On a copy of the pages: each check passes untouched and fails after one edit."""
    root = _copy(tmp_path)
    assert not quote_problems(root) and not scan_problems(root)
    assert not coverage_problems(root)
    # a figure changed in the benchmark record
    _edit(root / "docs/performance.md", "`step_scalars` 91 ns", "`step_scalars` 93 ns")
    assert any("docs/performance.md" in p and "91" in p for p in quote_problems(root))
    _edit(root / "docs/performance.md", "`step_scalars` 93 ns", "`step_scalars` 91 ns")
    # a figure changed on a scanned page
    _edit(root / "README.md", "| 91 ns |", "| 89 ns |")
    assert any("README.md" in p for p in quote_problems(root) + scan_problems(root))
    _edit(root / "README.md", "| 89 ns |", "| 91 ns |")
    # the measurement taken again, the pages not updated
    toml = root / "docs" / "measurements.toml"
    _edit(toml, "value = [91]\n", "value = [97]\n")
    stale = {p.split(":")[0] for p in quote_problems(root)}
    assert {"README.md", "docs/index.md", "docs/performance.md"} <= stale
    _edit(toml, "value = [97]\n", "value = [91]\n")
    # a page that starts quoting a recorded figure without being listed
    _edit(root / "docs/conventions.md", "\n", "\nOne step costs 253 ns.\n")
    assert any(p.startswith("docs/conventions.md:") for p in coverage_problems(root))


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
