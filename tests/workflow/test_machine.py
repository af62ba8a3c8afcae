"""The transition table: every (state, trigger) → new state or refusal, written out by hand."""

from __future__ import annotations

import itertools

import pytest
from transitions import MachineError

from dmp_teach.workflow import machine as m
from dmp_teach.workflow.advice import COMMANDS, Advice, refusal

# With every guard true. A missing entry means "refused".
EXPECTED: dict[str, dict[str, str]] = {
    "idle": {
        "start_demonstration": "demonstrating",
        "select_dmp": "ready",
        "reset": "idle",
    },
    "demonstrating": {
        "finish_demonstration": "creating_dmp",
        "abort": "ready",
        "reset": "idle",
    },
    "creating_dmp": {"fitted": "ready", "failed": "error"},
    "ready": {
        "start_demonstration": "demonstrating",
        "evaluate": "evaluating",
        "undo": "ready",
        "select_dmp": "ready",
        "reset": "idle",
    },
    "evaluating": {"executed": "awaiting_verdict", "failed": "error"},
    "awaiting_verdict": {
        "accept": "successful",
        "reject": "correcting",
        "undo": "ready",
        "select_dmp": "ready",
        "abort": "ready",
        "reset": "idle",
    },
    "correcting": {
        "mark_separation": "correcting",
        "back_off": "backing_off",
        "finish_correction": "modifying",
        "abort": "awaiting_verdict",
        "reset": "idle",
    },
    "backing_off": {
        "back_off": "backing_off",
        "release_back_off": "correcting",
        "abort": "awaiting_verdict",
        "reset": "idle",
    },
    "modifying": {"modified": "ready", "failed": "error"},
    "successful": {
        "start_demonstration": "demonstrating",
        "evaluate": "evaluating",
        "undo": "ready",
        "select_dmp": "ready",
        "reset": "idle",
    },
    "error": {"abort": "ready", "reset": "idle"},
}

# (state, trigger, guard that is false) → new state, or None for refused.
GUARDED: list[tuple[str, str, str, str | None]] = [
    ("demonstrating", "abort", "has_dmp", "idle"),
    ("error", "abort", "has_dmp", "idle"),
    ("ready", "evaluate", "has_dmp", None),
    ("successful", "evaluate", "has_dmp", None),
    ("ready", "undo", "has_parent", None),
    ("awaiting_verdict", "undo", "has_parent", None),
    ("successful", "undo", "has_parent", None),
    ("awaiting_verdict", "accept", "has_execution", None),
    ("awaiting_verdict", "reject", "has_execution", None),
    ("correcting", "finish_correction", "has_mark", None),
    ("correcting", "back_off", "can_back_off", None),
]


class Model:
    """A stub model whose guards are plain flags."""

    state: str

    def __init__(self, **guards: bool) -> None:
        self.flags = {g: True for g in m.GUARDS} | guards

    def has_dmp(self) -> bool:
        return self.flags["has_dmp"]

    def has_parent(self) -> bool:
        return self.flags["has_parent"]

    def has_execution(self) -> bool:
        return self.flags["has_execution"]

    def has_mark(self) -> bool:
        return self.flags["has_mark"]

    def can_back_off(self) -> bool:
        return self.flags["can_back_off"]


def _fire(state: str, trigger: str, **guards: bool) -> str | None:
    model = Model(**guards)
    machine = m.build_machine(model)
    machine.set_state(state, model=model)
    may = getattr(model, f"may_{trigger}")()
    try:
        ok = machine.events[trigger].trigger(model)
    except MachineError:
        ok = False
    assert may == ok, f"may_{trigger}() disagrees with firing it in {state}"
    if not ok:
        assert model.state == state, "a refused trigger must not change the state"
        return None
    return model.state


ALL_TRIGGERS = [*m.TRIGGERS, *m.AUTO_TRIGGERS]


def test_expected_covers_all_states() -> None:
    assert set(EXPECTED) == set(m.STATES)


@pytest.mark.parametrize(("state", "trigger"), list(itertools.product(m.STATES, ALL_TRIGGERS)))
def test_table(state: str, trigger: str) -> None:
    assert _fire(state, trigger) == EXPECTED[state].get(trigger)


@pytest.mark.parametrize(("state", "trigger", "guard", "expected"), GUARDED)
def test_guards(state: str, trigger: str, guard: str, expected: str | None) -> None:
    assert _fire(state, trigger, **{guard: False}) == expected


def test_guards_have_no_side_effects() -> None:
    model = Model(has_mark=False)
    machine = m.build_machine(model)
    machine.set_state("correcting", model=model)
    before = dict(model.flags)
    for trigger in ALL_TRIGGERS:
        getattr(model, f"may_{trigger}")()
    assert model.flags == before and model.state == "correcting"


def test_triggers_from_matches_table() -> None:
    for state in m.STATES:
        expected = tuple(t for t in m.TRIGGERS if t in EXPECTED[state])
        assert m.triggers_from(state) == expected


def test_refusal_messages_say_what_to_do_in_triggers() -> None:
    advice = refusal("mark_separation", "ready")
    assert advice.text == "No correction is being recorded: first {evaluate}, then {reject}"
    assert advice.triggers == ("evaluate", "reject")
    assert str(advice) == "No correction is being recorded: first evaluate, then reject"
    keys = {"evaluate": "e", "reject": "r"}
    assert advice.render(lambda t: f"press {keys[t]}") == (
        "No correction is being recorded: first press e, then press r"
    )
    assert str(refusal("mark_separation", "awaiting_verdict")).endswith(": first reject")
    assert str(refusal("accept", "evaluating")) == (
        "The robot is executing the DMP: wait until it has finished (or stop), then accept"
    )
    assert refusal("accept", "evaluating").triggers == ("stop", "accept")
    guard = refusal("finish_correction", "correcting", "has_mark")
    assert guard.triggers == ("mark_separation", "finish_correction")
    assert "unknown trigger" in str(refusal("fly", "idle"))
    assert refusal("fly", "idle").triggers == ()
    # in idle a DMP is picked or taught first
    assert str(refusal("accept", "idle")) == (
        "There is no evaluation to accept yet: first select dmp or start demonstration, "
        "then evaluate"
    )
    assert str(refusal("evaluate", "idle")) == (
        "Nothing to evaluate yet: first select dmp or start demonstration"
    )
    assert refusal("evaluate", "demonstrating").triggers == ("finish_demonstration",)
    assert refusal("abort", "idle").triggers == ("start_demonstration", "select_dmp")
    assert str(refusal("abort", "idle")).startswith("Nothing to cancel now: ")
    assert refusal("evaluate", "error").triggers == ("abort", "reset")
    # a trigger that is valid after all is not refused in words
    assert str(refusal("evaluate", "ready")) == "Nothing stops it now: evaluate"


def test_no_refusal_names_a_key() -> None:
    """Every refusal of every trigger in every state (and each failed guard) is facts and
    trigger placeholders: rendering each trigger as a marker leaves no key name behind."""
    for state in m.STATES:
        for trigger in m.TRIGGERS:
            for guard in (None, *m.GUARDS):
                advice = refusal(trigger, state, guard)
                text = advice.render(lambda t: "<T>")
                assert "press" not in text and "{" not in text, (state, trigger, text)
                assert set(advice.triggers) <= {*m.TRIGGERS, *COMMANDS}


def test_advice_renders_only_its_own_placeholders() -> None:
    advice = Advice.of("error {x} in {evaluate}: {abort} now, {abort} again")
    assert advice.triggers == ("evaluate", "abort")
    assert advice.render(str.upper) == "error {x} in EVALUATE: ABORT now, ABORT again"
    assert str(Advice("a {mark_separation}", ("mark_separation",))) == "a mark separation"
