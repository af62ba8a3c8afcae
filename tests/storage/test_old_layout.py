"""Records stored by the joint DMP's fixed layout (main 31ff257, before formulations owned their
schema) still load, verify their content hash and export unchanged.

``data/library_v1.sqlite3`` and ``data/export_v1.json`` were written by that code
(``data/make_library_v1.py``). The expected documents are read from the file independently of
the library code: the ``params`` JSON column plus the six ``.npy`` arrays in the order that
code wrote them.
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach.dmp import DMP
from dmp_teach.storage import Library

DATA = Path(__file__).parent / "data"
#: the array order of the old layout (storage/models.py DmpParameters.ARRAY_FIELDS at 31ff257)
OLD_ARRAYS = ("goal", "y0", "centers", "widths", "weights", "amplitude")


@pytest.fixture
def old_library(tmp_path: Path) -> Path:
    path = tmp_path / "old.sqlite3"
    shutil.copyfile(DATA / "library_v1.sqlite3", path)
    return path


def _raw_rows(path: Path) -> dict[int, tuple[dict[str, Any], str]]:
    """``id -> (document, stored content hash)``, read with sqlite3 and numpy only."""
    with sqlite3.connect(path) as conn:
        rows = conn.execute(
            "SELECT dmps.id, params, arrays, content_hash FROM dmps "
            "JOIN dmp_data ON dmp_data.dmp_id = dmps.id ORDER BY dmps.id"
        ).fetchall()
    conn.close()
    out = {}
    for id_, params, blob, chash in rows:
        doc = json.loads(params)
        buf = io.BytesIO(blob)
        for key in OLD_ARRAYS:
            doc[key] = np.load(buf, allow_pickle=False).tolist()
        out[int(id_)] = (doc, chash)
    return out


def _old_hash(doc: dict[str, Any]) -> str:
    # the old rule: canonical JSON of the document, y_range left out when null
    body = {k: v for k, v in doc.items() if not (k == "y_range" and v is None)}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def test_old_records_load_and_verify_their_hashes(old_library: Path) -> None:
    raw = _raw_rows(old_library)
    assert sorted(raw) == [1, 2, 3]
    assert raw[1][0]["y_range"] is not None and raw[2][0]["y_range"] is None
    with Library.open(old_library) as lib:
        listed = lib.list_dmps()
        assert [(s.id, s.name, s.n_dims, s.n_basis) for s in listed] == [
            (1, "fitted", 3, 12),
            (2, "no range", 3, 12),
            (3, "fitted", 3, 12),
        ]
        for id_, (doc, chash) in raw.items():
            assert _old_hash(doc) == chash  # the fixture is what the old code wrote
            rec = lib.get_dmp(id_)  # verify=True: the stored hash is checked
            assert rec.content_hash == chash == rec.parameters.content_hash()
            expected = {k: v for k, v in doc.items() if v is not None}
            assert rec.parameters.to_dmp_dict() == expected
            assert list(rec.parameters.to_dmp_dict()) == list(DMP.from_dict(doc).to_dict())
            got, want = rec.to_dmp().rollout(dt=0.004), DMP.from_dict(doc).rollout(dt=0.004)
            assert got.y.tobytes() == want.y.tobytes()
            assert lib.find_dmps_by_hash(chash)[0] == id_


def test_an_old_export_imports_as_the_same_record(old_library: Path, tmp_path: Path) -> None:
    old_export = json.loads((DATA / "export_v1.json").read_text())
    with Library.open(old_library) as lib:
        again = lib.import_dmp(old_export)  # same parameters: found by its hash
        assert not again.created and again.record.id == 1
        new_export = lib.export_dmp(1)
    stored_hash = _raw_rows(old_library)[1][1]
    assert new_export["library"]["exported_from"]["content_hash"] == stored_hash
    for doc in (old_export, new_export):
        doc["library"].pop("exported_at")
        doc["library"]["exported_from"].pop("content_hash")  # "" in the file (no digest there)
    assert new_export == old_export
    assert list(new_export) == list(old_export)  # the same key order in the file
    with Library.open(tmp_path / "fresh.sqlite3") as fresh:
        rec = fresh.import_dmp(old_export).record
    assert rec.content_hash == stored_hash


def test_new_records_keep_the_old_layout_for_the_joint_dmp(tmp_path: Path) -> None:
    """A joint DMP stored now is stored as before (its formulation's six arrays, in the old
    order), so the rule that reads old records reads new ones."""
    old = _raw_rows(DATA / "library_v1.sqlite3")[1][0]
    with Library.open(tmp_path / "new.sqlite3") as lib:
        rec = lib.add_dmp(DMP.from_dict(old), name="again", origin="import")
    doc, chash = _raw_rows(tmp_path / "new.sqlite3")[rec.id]
    assert doc == old and chash == rec.content_hash == _old_hash(old)
