"""The study's paired statistics and its summaries (no simulation)."""

from __future__ import annotations

import math

import pytest

from dmp_teach.errors import InvalidParameters
from dmp_teach.study import experiment as ex


@pytest.mark.parametrize(
    ("wins", "losses", "p"),
    [
        # exact two-sided: 2 * P(X <= min) with X ~ Bin(n, 1/2), capped at 1
        (0, 0, 1.0),
        (5, 0, 2 / 32),
        (0, 5, 2 / 32),
        (6, 1, 2 * (1 + 7) / 128),
        (3, 3, 1.0),
        (10, 0, 2 / 1024),
    ],
)
def test_mcnemar_exact_against_the_binomial(wins: int, losses: int, p: float) -> None:
    assert ex.mcnemar_p(wins, losses) == pytest.approx(p)


def test_mcnemar_is_symmetric_and_a_probability() -> None:
    for w in range(12):
        for v in range(12):
            p = ex.mcnemar_p(w, v)
            assert 0.0 < p <= 1.0 and p == ex.mcnemar_p(v, w)
    # 19 paper-only trials against 0: p below 1e-5 (the "p <= 0.01" a study can reach)
    assert ex.mcnemar_p(19, 0) < 1e-5


def _trial(seed: int, ok: dict[str, bool], effort: float = 9.0) -> ex.Trial:
    t = ex.Trial("C", seed, "realistic")
    for m, good in ok.items():
        t.outcomes[m] = ex.MethodOutcome(
            m, final_success=good, effort_s=effort, key_presses=3, demonstration_ok=seed != 3
        )
    return t


def test_summary_pairs_each_method_with_paper_on_the_same_trials() -> None:
    trials = [_trial(s, {"paper": True, "ycr-only": s == 0}) for s in range(6)]
    trials.append(_trial(6, {"paper": False, "ycr-only": True}))
    st = ex.summarize(trials, "C", "ycr-only", "realistic")
    assert st["vs_paper"] == {"paper_only": 5, "method_only": 1}
    assert st["mcnemar_p"] == pytest.approx(ex.mcnemar_p(5, 1))
    assert st["effort_s"] == 9.0 and st["key_presses"] == 3
    assert st["failed_corrections"] == 1  # seed 3's corrective demonstration failed
    own = ex.summarize(trials, "C", "paper", "realistic")
    assert own["mcnemar_p"] is None and own["successes"] == 6


def test_method_lists() -> None:
    assert ex.parse_methods("paper,ycr-only, reteach") == ("paper", "ycr-only", "reteach")
    assert ex.parse_methods("paper,paper") == ("paper",)
    assert ex.parse_methods("all") == ex.METHODS
    assert {"paper-exact", "ycr-only", "reteach"} <= set(ex.METHODS)
    with pytest.raises(InvalidParameters, match="unknown method 'goal'"):
        ex.parse_methods("paper,goal")
    assert math.isfinite(ex.wilson(3, 7)[0])


def test_the_hand_time_against_reteach_is_paired_by_trial() -> None:
    """``effort_vs_reteach``: the median of per-trial ratios on the trials where both ran (not
    the ratio of medians): 6/12, 9/9, 12/6 -> 1.0; a trial without reteach does not count."""
    trials = []
    for seed, (mine, theirs) in enumerate([(6.0, 12.0), (9.0, 9.0), (12.0, 6.0)]):
        t = _trial(seed, {"paper": True}, effort=mine)
        t.outcomes["reteach"] = ex.MethodOutcome("reteach", final_success=True, effort_s=theirs)
        trials.append(t)
    trials.append(_trial(3, {"paper": True}, effort=1.0))
    st = ex.summarize(trials, "C", "paper", "realistic")
    assert st["effort_vs_reteach"] == pytest.approx(1.0)
    assert st["effort_s_reteach"] == pytest.approx(9.0)
    assert st["effort_s"] == pytest.approx(7.5)  # its own median, over all 4 trials
    alone = ex.summarize(trials[3:], "C", "paper", "realistic")
    assert alone["effort_vs_reteach"] is None and alone["effort_s_reteach"] is None
