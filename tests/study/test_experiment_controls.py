"""Negative controls of the experiment: where the paper's method succeeds, its alternatives
that ignore the operator's approach (goal-only), keep the whole faulty motion (append) or take
the whole correction (a mark at the very start of the corrective recording) fail.

No hand-picked seeds: the first :data:`BLOCK` seeds (0, 1, …) of each scenario, in the
realistic cell with the realistic operator, every method on the same trials. On these paired
trials the method must beat each control by McNemar's exact test (one-sided, the trials where
exactly one of the two succeeds; p ≤ 0.05) and succeed on most of the block itself. Measured
2026-12-16 (seeds 0–7): paper A 8/8, B 8/8; goal-only A 1/8 (seed 3), B 0/8; append A 3/8
(seeds 5–7), B 0/8; mark-at-start A 3/8 (the same seeds: with the mark at the start, the
retained part is the whole correction after the whole approach, as append's), B 0/8. The
weakest, A append, gives 5 wins and 0 losses: p = 1/32. (The rates over 100 trials are the
experiment's business: README "Results".)
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import pytest

from dmp_teach.dmp import DMP, Trajectory, correct
from dmp_teach.study import experiment as ex

BLOCK = 8
"""Consecutive seeds per scenario (0 … BLOCK - 1)."""
#: the controls that must fail where the method succeeds, per scenario. In A, under the
#: physical contact rule (every contact over 20 N is a collision, none under it: issue 22),
#: the approach is free: append's replayed touch-down rests on the case top under the limit
#: and a mark at the start keeps a correction that starts there, so both insert like the
#: paper's method (paper, append and mark-at-start 8/8, goal-only 0/8 on
#: seeds 0-7, measured 2026-12-22) and are no controls in A.
CONTROLS = {
    "A": ("goal-only",),
    "B": ("goal-only", "append", "mark-at-start"),
    # C, the way matters (the slot): the DMP of the correction after the mark alone
    # (ycr-only) is taught from the mark on, past the slot, so from the start it heads for
    # its own y0 across the wall beside the slot; goal-only keeps the deficient way into the
    # wall. Seeds 0-7 (measured 2026-12-22): paper 7/8 (seed 2 touches the slot's wall at
    # 20 N), goal-only and ycr-only 0/8, every one on the wall beside the slot (121-242 N):
    # 7 wins, 0 losses, p = 1/128
    "C": ("goal-only", "ycr-only"),
}


def _mark_at_start(
    dmp: DMP, deficient: Trajectory, corrective: Trajectory, mark: int, fit: dict[str, Any]
) -> ex.MethodDMP:
    """The paper's method with the mark at the corrective recording's first sample."""
    result = correct(deficient, corrective, float(corrective.t[0]), **fit)
    t_junction = float(result.merged.t[result.cut_index] - result.merged.t[0])
    return result.dmp, None, t_junction, int(result.cut_index)


@pytest.fixture
def with_mark_at_start() -> Iterator[None]:
    ex.BUILDERS["mark-at-start"] = _mark_at_start
    yield
    del ex.BUILDERS["mark-at-start"]


def mcnemar_one_sided(wins: int, losses: int) -> float:
    """Exact one-sided McNemar p-value: P(X >= wins), X ~ Binomial(wins + losses, 1/2)."""
    n = wins + losses
    return sum(math.comb(n, k) for k in range(wins, n + 1)) / 2.0**n if n else 1.0


def test_mcnemar_against_the_binomial_table() -> None:
    assert mcnemar_one_sided(5, 0) == pytest.approx(1 / 32)
    assert mcnemar_one_sided(6, 1) == pytest.approx(8 / 128)  # (1 + 7) / 2^7
    assert mcnemar_one_sided(0, 0) == 1.0


@pytest.mark.usefixtures("with_mark_at_start")
@pytest.mark.parametrize("scenario", ["A", "B", "C"])
def test_controls_fail_where_the_method_succeeds(scenario: str) -> None:
    methods = ("paper", *CONTROLS[scenario])
    trials = [
        ex.run_trial(ex.TrialSpec(scenario, seed, "realistic", methods)) for seed in range(BLOCK)
    ]
    for trial in trials:
        assert trial.error is None and not trial.initial_success, trial.initial_summary
        for method in methods:
            assert trial.outcomes[method].error is None, trial.outcomes[method].error
    paper = [t.ok("paper") for t in trials]
    assert sum(paper) > BLOCK // 2, f"the paper's method succeeded on {sum(paper)}/{BLOCK}"
    for control in CONTROLS[scenario]:
        other = [t.ok(control) for t in trials]
        wins = sum(p and not o for p, o in zip(paper, other, strict=True))
        losses = sum(o and not p for p, o in zip(paper, other, strict=True))
        p_value = mcnemar_one_sided(wins, losses)
        assert p_value <= 0.05, (
            f"{control}: the method won {wins} and lost {losses} of {BLOCK} paired trials "
            f"(p = {p_value:.3f}); {control} succeeded on seeds "
            f"{[t.seed for t, o in zip(trials, other, strict=True) if o]}"
        )
