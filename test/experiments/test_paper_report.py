"""The paper report's verdicts: how a grid row's success is judged against the paper's claim."""

from __future__ import annotations

from sas_ros.experiments.paper_report import _verdict


def test_a_success_claim_agrees_at_or_above_the_papers_rate_and_is_partly_met_below_it() -> None:
    assert _verdict([0.98], 1, paper=0.76) == "agrees: ours 0.98 against the paper's 0.76"
    assert _verdict([0.6], 1, paper=0.76).startswith("agrees")  # within the margin below
    assert _verdict([0.2, 0.4], 2, paper=0.76).startswith("partly")
    assert _verdict([0.0, 0.0], 2, paper=0.76).startswith("disagrees")


def test_a_failure_claim_agrees_only_near_zero() -> None:
    assert _verdict([0.0, 0.1], 2, paper=0.0).startswith("agrees")
    assert _verdict([0.5], 1, paper=0.0).startswith("disagrees")


def test_a_verdict_says_how_many_runs_it_rests_on() -> None:
    assert _verdict([], 3, paper=0.76) == "pending: no run finished"
    assert _verdict([0.98], 3, paper=0.76).endswith("(so far: 1 of 3 runs)")
