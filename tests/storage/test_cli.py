"""`dmp-teach library ...` end to end (in-process), including user mistakes."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.dmp import DMP
from dmp_teach.storage import Library, open_library

from .conftest import trajectory


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def filled(db_path: Path) -> Path:
    t = np.linspace(0.0, 2.0, 400)
    y = np.c_[np.sin(t), np.cos(t), 0.5 * t]
    dmp = DMP.fit(t, y, n_basis=15, joint_names=["a", "b", "c"])
    with Library.open(db_path) as lib:
        root = lib.add_dmp(
            dmp,
            name="insert peg",
            origin="demonstration",
            context={"robot_model": "arm7", "scenario": "A", "operator_note": "first"},
        )
        d = lib.add_trajectory(trajectory(kind="deficient"), dmp_id=root.id)
        c = lib.add_trajectory(trajectory(kind="corrective"))
        lib.add_correction(
            parent_dmp_id=root.id,
            deficient_id=d.id,
            corrective_id=c.id,
            mark_time=1.2,
            mark_sample=300,
            auto_cut=410,
            final_cut=400,
            lam=5.0,
            result_dmp=dmp.with_tau(2.5),
        )
    return db_path


def test_list_and_show(capsys: pytest.CaptureFixture[str], filled: Path) -> None:
    code, out, _ = run(capsys, "library", "list", "--db", str(filled))
    assert code == 0
    lines = out.splitlines()
    assert lines[0].split()[:4] == ["ID", "NAME", "ORIGIN", "PARENT"]
    assert "correction" in lines[2] and " 1 " in lines[2]
    code, out, _ = run(capsys, "library", "list", "--db", str(filled), "--json")
    rows = json.loads(out)
    assert [(r["id"], r["origin"], r["parent_id"]) for r in rows] == [
        (1, "demonstration", None),
        (2, "correction", 1),
    ]
    code, out, _ = run(capsys, "library", "show", "1", "--db", str(filled))
    assert code == 0 and "DMP 1: insert peg" in out and "scenario  A" in out
    assert "tau     = 2 s" in out and "children  2" in out
    code, out, _ = run(capsys, "library", "show", "2", "--db", str(filled), "--json")
    doc = json.loads(out)
    assert doc["parameters"]["tau"] == 2.5 and doc["parent_id"] == 1 and doc["children"] == []


def test_env_var_selects_the_library(
    capsys: pytest.CaptureFixture[str], filled: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DMP_TEACH_DB", str(filled))
    code, out, _ = run(capsys, "library", "list", "--json")
    assert code == 0 and len(json.loads(out)) == 2


def test_set_history_export_import(
    capsys: pytest.CaptureFixture[str], filled: Path, tmp_path: Path
) -> None:
    db = ["--db", str(filled)]
    code, out, _ = run(capsys, "library", "set", "2", "--goal", "0.1,0.2,0.3", "--tau", "3", *db)
    assert code == 0 and "stored DMP 3" in out
    code, out, _ = run(capsys, "library", "set", "3", "--name", "renamed", "--json", *db)
    new = json.loads(out)
    assert new["id"] == 4 and new["parent_id"] == 3 and new["name"] == "renamed"
    assert new["parameters"]["goal"] == [0.1, 0.2, 0.3] and new["parameters"]["tau"] == 3.0
    code, out, _ = run(capsys, "library", "history", "4", *db)
    lines = out.splitlines()
    assert lines[0].startswith("DMP 1  insert peg")
    assert "correction 1" in lines[1] and "sample 400 (automatic 410, overridden)" in lines[1]
    assert lines[-1].startswith("DMP 4  renamed")
    code, out, _ = run(capsys, "library", "history", "4", "--json", *db)
    steps = json.loads(out)
    assert [s["dmp"]["id"] for s in steps] == [1, 2, 3, 4]
    assert steps[1]["correction"]["lam"] == 5.0

    export = tmp_path / "peg.json"
    code, out, _ = run(capsys, "library", "export", "4", "-o", str(export), *db)
    assert code == 0 and export.exists()
    other = ["--db", str(tmp_path / "other.sqlite3")]
    # a new library only with --create (a mistyped --db would make one silently)
    code, out, _ = run(capsys, "library", "import", str(export), "--json", "--create", *other)
    assert json.loads(out) == {"id": 1, "created": True, "name": "renamed"}
    code, out, _ = run(capsys, "library", "import", str(export), *other)
    assert code == 0 and "already in the library as DMP 1" in out
    code, out, _ = run(capsys, "library", "import", str(export), "--as-new", "--json", *other)
    assert json.loads(out)["id"] == 2
    # a plain DMP document (what `dmp-teach fit` writes) imports too, named after the file
    plain = tmp_path / "plain_fit.json"
    plain.write_text(json.dumps(Library.open(filled).get_dmp(1).to_dmp().to_dict()))
    code, out, _ = run(capsys, "library", "import", str(plain), "--json", *other)
    assert json.loads(out) == {"id": 3, "created": True, "name": "plain_fit"}


def test_delete_refuses_then_force_then_restore(
    capsys: pytest.CaptureFixture[str], filled: Path
) -> None:
    db = ["--db", str(filled)]
    code, _, err = run(capsys, "library", "delete", "1", *db)
    assert code == 2 and err.count("\n") == 1 and "DMP 2 depends on it" in err and "--force" in err
    code, out, _ = run(capsys, "library", "delete", "1", "--force", *db)
    assert code == 0 and "restore 1" in out
    code, out, _ = run(capsys, "library", "list", "--trash", "--json", *db)
    assert [r["id"] for r in json.loads(out)] == [1]
    code, out, _ = run(capsys, "library", "restore", "1", *db)
    assert code == 0 and "restored DMP 1" in out
    code, out, _ = run(capsys, "library", "list", "--trash", *db)
    assert "trash is empty" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["show", "x"], "a DMP id is a whole number"),
        (["show", "42"], "no DMP with id 42"),
        (["set", "1"], "nothing to change"),
        (["set", "1", "--goal", "1,2"], "goal has 2 values but DMP 1 has 3 joints"),
        (["set", "1", "--tau", "-1"], "tau must be a positive"),
        (["set", "1", "--tau", "1,2"], "--tau is one number"),
        (["set", "1", "--tau", "abc"], "--tau is one number of seconds like 8"),
        (["set", "1", "--name", " "], "name must not be empty"),
        (["set", "1", "--goal", "a,b,c"], "--goal must be comma-separated numbers"),
        (["export", "1", "-o", "/nonexistent/dir/x.json"], "does not exist"),
        (["import", "/nonexistent.json"], "no such file"),
        (["restore", "1"], "not in the trash"),
        (["show", "99999999999999999999999"], "a DMP id is a whole number"),  # was a traceback
        (["trajectory", "x", "-o", "/tmp/x.csv"], "a trajectory id is a whole number"),
        (["export", "1", "-o", "/proc/x.json"], "cannot write /proc/x.json"),  # was a traceback
        (["set", "1", "--goal", "1,2,nan"], "--goal must be finite numbers"),
    ],
)
def test_user_mistakes_are_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], filled: Path, argv: list[str], message: str
) -> None:
    before = hashlib.sha256(filled.read_bytes()).hexdigest()
    code, _, err = run(capsys, "library", *argv, "--db", str(filled))
    assert code == 2
    assert err.startswith("dmp-teach: error: ") and err.count("\n") == 1
    assert message in err
    assert len(Library.open(filled).list_dmps()) == 2
    assert hashlib.sha256(filled.read_bytes()).hexdigest() == before  # nothing was written


def test_invalid_imports_name_the_fields(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, filled: Path
) -> None:
    bad_json = tmp_path / "bad.json"
    bad_json.write_text('{"format": "dmp-teach/dmp",')
    code, _, err = run(capsys, "library", "import", str(bad_json), "--db", str(filled))
    assert code == 2 and "not valid JSON (line 1" in err
    doc = Library.open(filled).export_dmp(1)
    doc["tau"] = "slow"
    doc["weights"] = [1.0, 2.0]
    del doc["y0"]
    bad = tmp_path / "bad_fields.json"
    bad.write_text(json.dumps(doc))
    code, _, err = run(capsys, "library", "import", str(bad), "--db", str(filled))
    assert code == 2 and err.count("\n") == 1
    for field in ("tau", "weights", "y0"):
        assert f"{field}: " in err


def test_not_a_library_is_refused_and_unchanged(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n" * 20)
    before = notes.read_bytes()
    doc = tmp_path / "dmp.json"
    t = np.linspace(0.0, 1.0, 100)
    doc.write_text(json.dumps(DMP.fit(t, np.c_[t, t**2], n_basis=5).to_dict()))
    for argv in (["list"], ["show", "1"], ["import", str(doc)], ["info"]):
        code, _, err = run(capsys, "library", *argv, "--db", str(notes))
        assert code == 2 and "not a dmp-teach library" in err and err.count("\n") == 1
    assert notes.read_bytes() == before


def test_missing_library(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    db = ["--db", str(tmp_path / "none.sqlite3")]
    code, out, _ = run(capsys, "library", "list", *db)
    assert code == 0 and "empty" in out
    code, out, _ = run(capsys, "library", "list", "--json", *db)
    assert json.loads(out) == []
    code, _, err = run(capsys, "library", "show", "1", *db)
    assert code == 2 and "no library at" in err
    code, out, _ = run(capsys, "library", "info", "--json", *db)
    assert json.loads(out)["exists"] is False
    assert not (tmp_path / "none.sqlite3").exists()


def test_info(capsys: pytest.CaptureFixture[str], filled: Path) -> None:
    code, out, _ = run(capsys, "library", "info", "--json", "--db", str(filled))
    assert code == 0
    info = json.loads(out)
    assert info["dmps"] == 2 and info["trajectories"] == 2 and info["corrections"] == 1
    assert info["schema_version"] == 1


def test_save_helpers_store_fit_and_modify_results(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    import argparse

    from dmp_teach.cli.saving import save_fit, save_modify
    from dmp_teach.dmp import Trajectory
    from dmp_teach.workflow.steps import (
        CorrectionSpec,
        FitSpec,
        correct_recordings,
        fit_recording,
    )

    db = tmp_path / "lib.sqlite3"
    t = np.linspace(0.0, 2.0, 500)
    demo = Trajectory(t, np.c_[np.sin(t), 0.3 * t], ("a", "b"))
    fitted = fit_recording(demo, FitSpec.of({"n_basis": 20}))
    dmp = fitted.dmp
    args = argparse.Namespace(db=str(db), name=None, note="by hand", parent=None)
    dmp_id = save_fit(args, fitted, demo, source=Path("peg_demo.csv"))
    assert "saved DMP 1 (peg_demo)" in capsys.readouterr().err
    deficient = dmp.rollout(0.004).with_kind("deficient")
    k = 300
    back = deficient.y[::-1][: deficient.n_samples - k]
    fwd = deficient.y[k] + np.linspace(0, 1, 200)[:, None] * np.array([0.05, 0.05])
    y_c = np.vstack([back, fwd[1:]])
    t_c = np.arange(y_c.shape[0]) * 0.004
    corrective = Trajectory(t_c, y_c, ("a", "b"), "corrective")
    corrected = correct_recordings(
        deficient, corrective, float(t_c[back.shape[0] - 1]), CorrectionSpec(lam=1e6)
    )
    args.parent = str(dmp_id)
    args.note = None
    new_id = save_modify(
        args, corrected, deficient, corrective, sources=(Path("d.csv"), Path("c.csv"))
    )
    assert f"saved DMP {new_id} (correction 1 of DMP 1" in capsys.readouterr().err
    with Library.open(db) as lib:
        fitted = lib.get_dmp(dmp_id)
        assert fitted.context.operator_note == "by hand" and fitted.origin == "demonstration"
        assert [s.kind for s in lib.list_trajectories(dmp_id=dmp_id)] == [
            "demonstration",
            "deficient",
        ]
        new = lib.get_dmp(new_id)
        assert new.parent_id == dmp_id and new.name == "peg_demo"
        assert new.context.operator_note == "by hand"  # inherited from the parent
        assert [s.dmp.id for s in lib.lineage(new_id)] == [dmp_id, new_id]
        assert fitted.context.fit is not None and fitted.context.fit["options"] == {"n_basis": 20}
        assert new.context.fit is None  # a correction's spec is its correction record's
        (record,) = lib.list_corrections(dmp_id=new_id)
        assert record.spec is not None and record.spec["lam"] == 1e6


def test_fit_and_modify_save_into_the_library(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, library_url: str
) -> None:
    """On every backend: ``--db`` an SQLite file or a ``postgresql://`` library."""
    from dmp_teach.dmp import Trajectory, write_csv

    db = ["--db", library_url]
    t = np.arange(0, 750) * 0.004
    demo = Trajectory(t, np.c_[np.sin(t), 0.3 * t, np.cos(t)], ("a", "b", "c"))
    write_csv(tmp_path / "demo.csv", demo)
    code, _, err = run(
        capsys, "fit", str(tmp_path / "demo.csv"), "-o", str(tmp_path / "d.json"), "--save", *db
    )
    assert code == 0 and "saved DMP 1 (demo)" in err
    dmp = DMP.from_dict(json.loads((tmp_path / "d.json").read_text()))
    deficient = dmp.rollout(0.004).with_kind("deficient")
    k = 400
    back = deficient.y[::-1][: deficient.n_samples - k]
    fwd = deficient.y[k] + np.linspace(0, 1, 250)[:, None] * np.array([0.05, -0.04, 0.03])
    y_c = np.vstack([back, fwd[1:]])
    corrective = Trajectory(np.arange(y_c.shape[0]) * 0.004, y_c, ("a", "b", "c"))
    write_csv(tmp_path / "def.csv", deficient)
    write_csv(tmp_path / "cor.csv", corrective)
    mark = f"{(back.shape[0] - 1) * 0.004:.3f}"
    argv = ["modify", "--deficient", str(tmp_path / "def.csv")]
    argv += ["--corrective", str(tmp_path / "cor.csv"), "--mark-time", mark]
    argv += ["-o", str(tmp_path / "new.json"), "--parent", "1", "--note", "fixed the end", *db]
    code, _, err = run(capsys, *argv)  # --parent / --note imply --save
    assert code == 0 and "saved DMP 2 (correction 1 of DMP 1" in err
    code, out, _ = run(capsys, "library", "history", "2", "--json", *db)
    steps = json.loads(out)
    assert [s["dmp"]["id"] for s in steps] == [1, 2]
    assert steps[1]["correction"]["deficient_id"] == 2
    assert steps[1]["dmp"]["operator_note"] == "fixed the end"
    with open_library(library_url) as lib:
        saved = lib.get_dmp(2).to_dmp()
        written = DMP.from_dict(json.loads((tmp_path / "new.json").read_text()))
        assert saved.rollout(0.004).y.tobytes() == written.rollout(0.004).y.tobytes()
        kinds = [s.kind for s in lib.list_trajectories()]
        assert kinds == ["demonstration", "deficient", "corrective", "merged"]
    code, _, err = run(capsys, *argv[:-2], "--parent", "99", *db)
    assert code == 2 and "no DMP with id 99" in err and err.count("\n") == 1


def test_trajectories_list_and_csv_export(
    capsys: pytest.CaptureFixture[str], filled: Path, tmp_path: Path
) -> None:
    from dmp_teach.dmp import read_csv

    db = ["--db", str(filled)]
    code, out, _ = run(capsys, "library", "trajectories", *db)
    assert code == 0 and "deficient" in out and "corrective" in out
    code, out, _ = run(capsys, "library", "trajectories", "--dmp", "1", "--json", *db)
    assert [(r["id"], r["kind"]) for r in json.loads(out)] == [(1, "deficient")]
    code, _, err = run(capsys, "library", "trajectories", "--kind", "dance", *db)
    assert code == 2 and "unknown trajectory kind" in err
    out_csv = tmp_path / "def.csv"
    code, out, _ = run(capsys, "library", "trajectory", "1", "-o", str(out_csv), *db)
    assert code == 0 and "wrote trajectory 1" in out
    back = read_csv(out_csv, "deficient")
    stored = Library.open(filled).get_trajectory(1)
    assert back.y.tobytes() == stored.y.tobytes() and back.joint_names == stored.joint_names
    code, _, err = run(capsys, "library", "trajectory", "9", "-o", str(out_csv), *db)
    assert code == 2 and "no trajectory with id 9" in err


@pytest.mark.parametrize("command", [["export", "1"], ["trajectory", "1"]])
def test_outputs_never_overwrite_the_library(
    capsys: pytest.CaptureFixture[str], filled: Path, command: list[str]
) -> None:
    before = hashlib.sha256(filled.read_bytes()).hexdigest()
    for out in (filled, Path(f"{filled}-wal")):
        code, _, err = run(capsys, "library", *command, "-o", str(out), "--db", str(filled))
        assert code == 2 and err.count("\n") == 1 and "refusing to overwrite" in err
    assert hashlib.sha256(filled.read_bytes()).hexdigest() == before  # was overwritten
    assert len(Library.open(filled).list_dmps()) == 2


def test_export_file_mode_follows_the_umask(
    capsys: pytest.CaptureFixture[str], filled: Path, tmp_path: Path
) -> None:
    import os

    old = os.umask(0o022)
    try:
        code, _, _ = run(
            capsys, "library", "export", "1", "-o", str(tmp_path / "e.json"), "--db", str(filled)
        )
    finally:
        os.umask(old)
    assert code == 0
    assert (tmp_path / "e.json").stat().st_mode & 0o777 == 0o644  # was 0o600 (mkstemp)


def test_a_bad_import_creates_no_library(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    doc = tmp_path / "v2.json"
    doc.write_text(json.dumps({"format": "dmp-teach/dmp", "version": 2}))
    db = tmp_path / "new.sqlite3"
    code, _, err = run(capsys, "library", "import", str(doc), "--db", str(db))
    assert code == 2 and "newer than this dmp-teach reads" in err
    assert not db.exists()  # was created (empty) before the document was checked


def test_a_damaged_library_is_one_line_and_left_alone(
    capsys: pytest.CaptureFixture[str], filled: Path, tmp_path: Path
) -> None:
    with Library.open(filled) as lib:  # enough pages to damage the middle of
        for _ in range(3):
            lib.add_trajectory(trajectory(n=2000, n_dims=7))
    data = filled.read_bytes()
    truncated, garbled = tmp_path / "truncated.sqlite3", tmp_path / "garbled.sqlite3"
    truncated.write_bytes(data[:8192])
    middle = bytearray(data)
    middle[20_000:60_000] = b"\xab" * 40_000
    garbled.write_bytes(bytes(middle))
    for db in (truncated, garbled):
        before = db.read_bytes()
        for argv in (["info"], ["show", "1"], ["trajectory", "1", "-o", str(tmp_path / "t.csv")]):
            code, _, err = run(capsys, "library", *argv, "--db", str(db))
            assert code == 2, (db.name, argv, err)  # was a sqlite3.DatabaseError traceback
            assert err.count("\n") == 1 and "the file is damaged" in err and ".recover" in err
        assert db.read_bytes() == before
