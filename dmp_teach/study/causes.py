"""Why a method failed in a trial, in one phrase: what the report's "why they failed" table
counts (``failure_causes`` in ``results.json``).

A failed trial has one cause, the first of these that applies (the order in which a person
looking at the run would name it):

1. the trial itself stopped with an error, or its deficient DMP did the task (it must not);
2. the method's DMP was never executed: the engine refused the correction (a mark too far
   from the deficient motion: ``CorrectionError``), the arm's limits refused its reference
   (``LimitViolation``), or another error;
3. it hit something over the force limit: named by the *first* thing it hit
   ("hit the wall beside the slot"), in the task check's words
   (the task result's ``first_hit``, kept as ``MethodOutcome.first_hit``);
4. it jammed in the hole without a collision over the limit;
5. it reached the hole but not the task check's depth and offset ("not inserted"), the peg
   ended tilted, or it was stopped.

Whether the operator's own correction (or new demonstration) had failed is counted apart
(``failed_corrections``): it is about the input, not about what the method did with it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

from dmp_teach.study.outcomes import Trial

#: the causes of a method's DMP not running at all, by the error's exception class
REFUSALS = {
    "CorrectionError": "the engine refused the correction",
    "LimitViolation": "the arm's limits refused the motion",
}


def failure_cause(trial: Trial, method: str) -> str | None:
    """Why ``method`` failed in ``trial`` (``None`` when it succeeded); see the module."""
    if trial.ok(method):
        return None
    if trial.error is not None:
        return "the trial stopped with an error"
    if trial.initial_success:
        return "the deficient DMP did the task"
    outcome = trial.outcomes.get(method)
    if outcome is None:
        return "the method did not run"
    if outcome.error is not None:
        kind = outcome.error.split(":", 1)[0]
        return REFUSALS.get(kind, f"error ({kind})")
    if outcome.collision:
        return f"hit {outcome.first_hit}" if outcome.first_hit else "a collision"
    if outcome.jammed:
        return "jammed in the hole"
    return "not inserted"


def count_causes(trials: Sequence[Trial], method: str) -> dict[str, int]:
    """How often each cause ended ``method``'s trials, most frequent first (ties by name);
    the counts add up to the trials it failed."""
    causes = Counter(c for t in trials if (c := failure_cause(t, method)) is not None)
    return dict(sorted(causes.items(), key=lambda kv: (-kv[1], kv[0])))
