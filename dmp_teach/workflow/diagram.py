"""The state diagram (mermaid), generated from the running machine.

``python -m dmp_teach.workflow.diagram`` rewrites ``docs/state-diagram.md``;
``python -m dmp_teach.workflow.diagram --check`` exits 1 when the committed file differs.
The edges are read from a :class:`transitions.Machine` built by
:func:`~dmp_teach.workflow.machine.build_machine` (its ``events`` and their transitions), so the
picture is the machine the session runs, not a copy of it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dmp_teach.workflow import machine as m

DEFAULT_PATH = Path(__file__).resolve().parents[2] / "docs" / "state-diagram.md"


class _Probe:
    """A model for building the machine: guards exist, values do not matter."""

    state: str

    def has_dmp(self) -> bool:
        return True

    def has_parent(self) -> bool:
        return True

    def has_execution(self) -> bool:
        return True

    def has_mark(self) -> bool:
        return True

    def can_back_off(self) -> bool:
        return True


def edges() -> list[tuple[str, str, str, str]]:
    """``(source, dest, trigger, guard text)`` for every transition of the machine.

    Internal transitions (no state change) have ``dest == source``.
    """
    machine = m.build_machine(_Probe())
    out: list[tuple[str, str, str, str]] = []
    for name, event in machine.events.items():
        for source, transitions in event.transitions.items():
            for tr in transitions:
                guards = [c.func if c.target else f"not {c.func}" for c in tr.conditions]
                dest = tr.dest if tr.dest is not None else source
                out.append((source, dest, name, ", ".join(str(g) for g in guards)))
    order = {s: i for i, s in enumerate(m.STATES)}
    out.sort(key=lambda e: (order[e[0]], order[e[1]], e[2], e[3]))
    return out


def mermaid() -> str:
    """The ``stateDiagram-v2`` source."""
    lines = ["stateDiagram-v2", "    direction TB"]
    lines.append(f"    [*] --> {m.IDLE}")
    for source, dest, trigger, guard in edges():
        label = trigger if trigger in m.TRIGGERS else f"({trigger}, automatic)"
        if guard:
            label += f" [{guard}]"
        lines.append(f"    {source} --> {dest}: {label}")
    return "\n".join(lines) + "\n"


def document() -> str:
    """The whole ``docs/state-diagram.md``."""
    rows = "\n".join(
        f"| `{s}` | {m.STATE_DESCRIPTIONS[s]} | "
        f"{', '.join(f'`{t}`' for t in m.triggers_from(s)) or '(automatic step)'} |"
        for s in m.STATES
    )
    guards = "\n".join(f"| `{g}` | {text} |" for g, text in m.GUARDS.items())
    return (
        "# The teaching workflow: state diagram\n\n"
        "Generated from `dmp_teach/workflow/machine.py` by "
        "`python -m dmp_teach.workflow.diagram` — do not edit by hand; "
        "`tests/workflow/test_diagram.py` fails when this file and the machine disagree.\n\n"
        "Operator triggers are plain labels; `(name, automatic)` edges are fired by the session "
        "itself after a software step; `[guard]` must hold for the edge to apply.\n\n"
        "```mermaid\n" + mermaid() + "```\n\n"
        "## States and the operator triggers valid in them\n\n"
        "| state | meaning | triggers (guards permitting) |\n|---|---|---|\n" + rows + "\n\n"
        "## Guards\n\n| guard | holds when |\n|---|---|\n" + guards + "\n"
    )


def main(argv: list[str] | None = None) -> int:
    """Write (or ``--check``) the diagram file."""
    parser = argparse.ArgumentParser(prog="python -m dmp_teach.workflow.diagram")
    parser.add_argument("path", nargs="?", type=Path, default=DEFAULT_PATH)
    parser.add_argument("--check", action="store_true", help="exit 1 if the file is stale")
    args = parser.parse_args(argv)
    text = document()
    if args.check:
        current = args.path.read_text() if args.path.exists() else ""
        if current != text:
            hint = "run python -m dmp_teach.workflow.diagram"
            print(f"{args.path} is stale; {hint}", file=sys.stderr)
            return 1
        return 0
    args.path.write_text(text)
    print(f"wrote {args.path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
