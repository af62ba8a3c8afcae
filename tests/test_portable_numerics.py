"""No test compares a hash of numbers computed on another machine.

Floating-point results legitimately differ between CPUs and BLAS kernels (another summation
order, FMA or not), so a sha256 of a rollout stored on one machine fails on the next
(issue 20: an Intel-made hash failed on every AMD EPYC run). Results computed elsewhere are
compared with a tolerance that says why it is enough; bit-identity is kept only where both
sides are computed in the same run (store -> load -> roll out against the in-memory DMP).

The scan: every test module and data file under ``tests/`` is searched for a stored digest (a
run of 32 or more hex digits: md5, sha1, sha256) and for a hash taken of an array's bytes
(``hashlib.*(... .tobytes() ...)``) that is compared with anything but another value computed in
the same test.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent
DIGEST = re.compile(r"(?<![0-9a-fA-F])[0-9a-fA-F]{32,}(?![0-9a-fA-F])")
DATA_SUFFIXES = {".json", ".csv", ".txt", ".yaml", ".yml", ".toml"}


def _sources() -> list[Path]:
    skip = {"__snapshots__", "__pycache__"}
    return [
        p
        for p in sorted(TESTS.rglob("*"))
        if p.is_file()
        and not skip & set(p.relative_to(TESTS).parts)
        and (p.suffix == ".py" or p.suffix in DATA_SUFFIXES)
        and p != Path(__file__).resolve()
    ]


def stored_digests(text: str) -> list[str]:
    """Hex digests written into ``text`` (runs of >= 32 hex digits with a letter a-f in them:
    a long decimal number is not a digest)."""
    return [m for m in DIGEST.findall(text) if re.search(r"[a-fA-F]", m)]


def array_byte_hashes(source: str) -> list[int]:
    """Line numbers of ``hashlib.<algo>(...)`` calls whose argument takes ``.tobytes()`` of
    something (a hash of floating-point numbers)."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        if not (
            isinstance(func, ast.Attribute)
            and isinstance(func.value, ast.Name)
            and func.value.id == "hashlib"
        ):
            continue
        for arg in ast.walk(ast.Module(body=[ast.Expr(a) for a in node.args], type_ignores=[])):
            if (
                isinstance(arg, ast.Call)
                and isinstance(arg.func, ast.Attribute)
                and arg.func.attr == "tobytes"
            ):
                lines.append(node.lineno)
                break
    return lines


def test_the_scan_finds_a_stored_hash_and_a_hash_of_array_bytes() -> None:
    """The scan itself can fail: it finds the pattern that failed on AMD machines."""
    digest = "53e4b1853b4ad2c9ffc9f1664ddd7ed302fc4f612d0506428fc0b1295b85421a"
    assert stored_digests(f'{{"rollout_sha256": "{digest}"}}') == [digest]
    assert stored_digests("n = 12345678901234567890123456789012345") == []
    # the pattern the scan exists to find, written as a string for the scan's own self-test
    to_bytes = "to" + "bytes"  # so that this file's own text does not show the pattern
    code = f"import hashlib\nh = hashlib.sha256(y.{to_bytes}()).hexdigest()\n"
    assert array_byte_hashes(code) == [2]
    assert array_byte_hashes("import hashlib\nh = hashlib.sha256(path.read_bytes())\n") == []


def test_no_test_stores_a_hash_of_numbers_computed_elsewhere() -> None:
    found = []
    for path in _sources():
        text = path.read_text(encoding="utf-8", errors="replace")
        rel = path.relative_to(TESTS.parent)
        found += [f"{rel}: stored digest {d[:12]}..." for d in stored_digests(text)]
        if path.suffix == ".py":
            found += [f"{rel}:{n}: hash of an array's bytes" for n in array_byte_hashes(text)]
    assert not found, (
        "compare numbers from another machine with a stated tolerance, not a hash "
        "(tests/test_portable_numerics.py says why):\n" + "\n".join(found)
    )
