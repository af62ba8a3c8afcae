"""Are two study results equal except for their timings?

Usage::

    .venv/bin/python bench/same_results.py OLD/results.json NEW/results.json

For a change meant to make ``dmp-teach experiment`` faster without changing what it measures:
the two files (``--json`` or a report's ``results.json``) must hold the same keys and values
everywhere, except the keys that time the run itself (:data:`TIMING_KEYS`: the correction's
milliseconds per trial and their median, the run's wall clock), which are left out on both
sides. Floats are compared exactly (``==``; JSON writes them with ``repr``, so an equal float
is the bit). Prints ``same`` and exits 0, or prints the first differences (at most
``--show``, with their JSON paths) and exits 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

#: keys whose values are timings of this run, not results (left out of the comparison)
TIMING_KEYS = frozenset({"modify_ms", "wall_s", "wall_time_s", "command"})


def differences(a: Any, b: Any, path: str = "$") -> list[str]:
    """Every place where ``a`` and ``b`` (parsed JSON) differ, outside :data:`TIMING_KEYS`,
    as ``"path: a != b"`` lines (a key missing on one side is a difference)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(set(a) | set(b)):
            if key in TIMING_KEYS:
                continue
            where = f"{path}.{key}"
            if key not in a or key not in b:
                out.append(f"{where}: only in {'new' if key not in a else 'old'}")
            else:
                out.extend(differences(a[key], b[key], where))
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items != {len(b)} items"]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in differences(x, y, f"{path}[{i}]")
        ]
    same = a == b and type(a) is type(b)
    return [] if same else [f"{path}: {a!r} != {b!r}"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--show", type=int, default=20, help="differences printed (default 20)")
    args = parser.parse_args(argv)
    docs = [json.loads(p.read_text(encoding="utf-8")) for p in (args.old, args.new)]
    found = differences(*docs)
    if not found:
        print("same")
        return 0
    print(f"{len(found)} differences:")
    for line in found[: args.show]:
        print("  " + line)
    return 1


if __name__ == "__main__":
    sys.exit(main())
