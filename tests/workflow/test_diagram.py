"""The committed state diagram is the machine's."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from dmp_teach.workflow import diagram
from dmp_teach.workflow import machine as m


def test_committed_diagram_matches_machine() -> None:
    committed = diagram.DEFAULT_PATH.read_text()
    assert committed == diagram.document(), (
        "docs/state-diagram.md is stale: run `python -m dmp_teach.workflow.diagram`"
    )


def test_every_transition_is_drawn() -> None:
    drawn = {(s, d, t) for s, d, t, _ in diagram.edges()}
    for spec in m.TRANSITIONS:
        for source in spec.source:
            assert (source, spec.dest or source, spec.trigger) in drawn
    text = diagram.mermaid()
    assert "correcting --> modifying: finish_correction [has_mark]" in text
    assert "demonstrating --> idle: abort [not has_dmp]" in text
    assert "creating_dmp --> ready: (fitted, automatic)" in text


def test_check_mode_detects_a_stale_file(tmp_path: Path) -> None:
    path = tmp_path / "d.md"
    path.write_text("old\n")
    assert diagram.main([str(path), "--check"]) == 1
    assert diagram.main([str(path)]) == 0
    assert diagram.main([str(path), "--check"]) == 0
    assert path.read_text() == diagram.document()


def test_module_entry_point_checks_the_committed_file() -> None:
    cmd = [sys.executable, "-m", "dmp_teach.workflow.diagram", "--check"]
    assert subprocess.run(cmd, capture_output=True).returncode == 0
