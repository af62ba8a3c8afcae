"""Each test file's measured worker-seconds (``tests/durations.json``), for scheduling only.

``./scripts/test`` runs pytest-xdist with ``--dist loadfile``: a file's tests run on one worker,
and files are handed out in collection order. tests/conftest.py orders the files longest first
by these figures (longest-processing-time first), so the franky-sim file (85 worker-s) does not
start last and leave the other workers idle at the end. A stale or missing figure costs time,
never a result: a file not listed counts as 0 s and runs among the short ones.

Refresh after the suite changed much (the figures of a JUnit XML report, summed per file)::

    ./scripts/test --junitxml=/tmp/junit.xml
    .venv/bin/python -m tests.durations /tmp/junit.xml [MORE.xml ...]
"""

from __future__ import annotations

import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

FIGURES = Path(__file__).with_name("durations.json")


def load() -> dict[str, float]:
    """``{path relative to the repository: worker-seconds}``; empty when the file is absent."""
    try:
        figures = json.loads(FIGURES.read_text())
    except (OSError, ValueError):
        return {}
    return {str(path): float(seconds) for path, seconds in figures.get("files", {}).items()}


def per_file(reports: list[Path]) -> dict[str, float]:
    """Sum every test case's time per file over JUnit XML ``reports`` (a later report's file
    replaces an earlier one's)."""
    figures: dict[str, float] = {}
    for report in reports:
        sums: dict[str, float] = {}
        for case in ET.parse(report).getroot().iter("testcase"):
            path = case.get("classname", "").replace(".", "/") + ".py"
            sums[path] = sums.get(path, 0.0) + float(case.get("time", 0.0))
        figures.update(sums)
    return figures


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    figures = per_file([Path(arg) for arg in argv])
    ordered = dict(sorted(figures.items(), key=lambda item: -item[1]))
    text = {
        "about": "worker-seconds per test file, for scheduling only (tests/durations.py)",
        "files": {path: round(seconds, 1) for path, seconds in ordered.items()},
    }
    FIGURES.write_text(json.dumps(text, indent=1) + "\n")
    print(f"{FIGURES}: {len(ordered)} files, {sum(ordered.values()):.0f} worker-s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
