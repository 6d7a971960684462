"""The claims table's one line per claim: the decisive check is the one furthest over its limit
when the claim fails, else the one closest to its limit; the rendered table has one row per
claim with its verdict and that number, the detail below it."""

from __future__ import annotations

import math

import pytest
from phri.experiments.claims import Check, Claim


def _claim(*checks: Check) -> Claim:
    return Claim("9", "a claim", ["fig05_joint1_torque"], list(checks), "as the paper")


def test_the_margin_is_the_room_to_the_limit_as_a_fraction_of_it():
    assert Check("a", 0.08, 0.1).margin == pytest.approx(0.2)
    assert Check("b", 0.12, 0.1).margin == pytest.approx(-0.2)
    assert Check("c", 0.91, 0.7, op=">=").margin == pytest.approx(0.3)
    assert Check("d", 3.0, 0.0).margin == pytest.approx(-3.0)  # a limit of 0: in the unit
    assert Check("e", None, 1.0).margin == -math.inf
    assert Check("f", 5.0).margin is None


def test_the_decisive_check_is_the_worst_failure_else_the_closest_to_its_limit():
    near = Check("near", 0.095, 0.1)
    far = Check("far", 0.01, 0.1)
    corr = Check("corr", 0.75, 0.7, op=">=")
    reported = Check("reported", 123.0)
    assert _claim(far, near, corr, reported).decisive is near
    over = Check("over", 0.5, 0.1)
    bit = Check("a bit over", 0.11, 0.1)
    claim = _claim(far, bit, over, near)
    assert not claim.holds and claim.decisive is over
    assert _claim(reported).decisive is None
    assert claim.to_dict()["decisive"] == "over"


def test_the_rendered_table_has_one_line_per_claim():
    from phri.report.document import render_markdown
    from phri.report.reproduction import claims_table

    checks = [Check(f"check {k}", 0.01 * k, 0.1) for k in range(22)]  # one of them over
    claims = [
        _claim(Check("near", 0.095, 0.1), Check("far", 0.01, 0.1), Check("only reported", 3.0)),
        _claim(*checks),
    ]
    md = render_markdown(claims_table(claims))
    rows = [line for line in md.splitlines() if line.startswith("| 9 |")]
    assert len(rows) == 2
    assert "✓ holds (2 of 2 checks)" in rows[0] and "near: 0.095 (limit <= 0.1) ✓" in rows[0]
    assert "far" not in rows[0] and "only reported" not in rows[0]
    # the worst failure decides (check 21 is 110 % of its limit), nothing else in the line
    assert "✗ **does not hold** (11 of 22 checks)" in rows[1]
    assert "check 21: 0.21 (limit <= 0.1) ✗" in rows[1] and "check 20" not in rows[1]
    assert "<br>" not in md
