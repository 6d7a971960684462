"""Every script in examples/ runs to the end (each checks its own result with an assertion and
takes a few seconds): the documentation's examples cannot go stale."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))


def test_there_are_examples():
    assert len(EXAMPLES) >= 5, EXAMPLES


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    proc = subprocess.run(
        [sys.executable, str(script), str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.strip(), "an example prints what it shows"
    assert "Traceback" not in proc.stderr


# ---- the documentation's first code blocks run as written ----------------------------------------
ROOT = Path(__file__).resolve().parent.parent
# (page, the index of its Python block, what the block must print)
DOC_BLOCKS = [
    ("README.md", 0, "0.501"),  # the Example: detected at 0.501 s, on link 2 of three
    ("docs/index.md", 0, None),
    ("docs/getting-started.md", 0, "1 "),  # the loop: a push on link 1 detected and estimated
]


def python_blocks(page: str) -> list[str]:
    text = (ROOT / page).read_text(encoding="utf-8")
    blocks, inside, current = [], False, []
    for line in text.splitlines():
        if not inside and line.strip() == "```python":
            inside, current = True, []
        elif inside and line.strip() == "```":
            inside = False
            blocks.append("\n".join(current) + "\n")
        elif inside:
            current.append(line)
    return blocks


@pytest.mark.parametrize(("page", "index", "expected"), DOC_BLOCKS, ids=[b[0] for b in DOC_BLOCKS])
def test_doc_code_block_runs(page, index, expected, tmp_path):
    block = python_blocks(page)[index]
    proc = subprocess.run(
        [sys.executable, "-c", block],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert proc.returncode == 0, f"{page}, block {index}:\n{block}\n{proc.stderr}"
    if expected is not None:
        assert proc.stdout.startswith(expected), proc.stdout
