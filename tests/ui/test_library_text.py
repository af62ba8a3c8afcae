"""The TUI's library view escapes names and notes another program stored (no terminal codes)."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np

from dmp_teach.dmp import DMP
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.storage import Library
from dmp_teach.ui import library_view


def _doc() -> dict[str, object]:
    t = np.linspace(0.0, 1.0, 101)
    y = np.stack([np.sin(t), t**2], axis=1)
    return DMP.fit_trajectory(Trajectory(t=t, y=y, joint_names=("j1", "j2"))).to_dict()


def test_names_and_notes_are_shown_escaped(tmp_path: Path) -> None:
    db = tmp_path / "lib.db"
    with Library.open(db) as lib:
        lib.add_dmp(_doc(), name="plain", origin="demonstration", context={"operator_note": "x"})
    with sqlite3.connect(db) as raw:  # another program wrote these
        raw.execute("UPDATE dmps SET name = ?", ("red\x1b[31m\nline",))
        ctx = json.loads(raw.execute("SELECT context FROM dmps").fetchone()[0])
        ctx["operator_note"] = "bell\x07\x1b]0;title\x07"
        raw.execute("UPDATE dmps SET context = ?", (json.dumps(ctx),))
    raw.close()
    with Library.open(db, readonly=True) as lib:
        shown = [
            library_view.list_rows(lib)[0].lineage,
            library_view.describe(lib, 1).plain,
            library_view.edit_info(lib, 1)[0],
        ]
    for text in shown:
        assert "\x1b" not in text and "\x07" not in text, text
        assert r"red\x1b[31m\nline" in text
    assert r"bell\x07\x1b]0;title\x07" in shown[1]
