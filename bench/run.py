"""Run every benchmark side by side with its peer and print one table.

Usage::

    .venv/bin/python bench/run.py [--quick] [--only NAME ...] [--json OUT.json]

Each ``bench/bench_<name>.py`` module defines ``run(quick: bool) -> list[Row]`` (``Row`` from
``bench/common.py``). Ratios are ``peer / ours`` for times (bigger is better) and the targets
are the issue's; a target is a statement about a *ratio* or an absolute bound measured in the
same run, never a timed unit test.
"""

from __future__ import annotations

import argparse
import importlib
import json
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from common import Row, format_table


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (smoke test)")
    parser.add_argument("--only", nargs="*", default=None, help="benchmark module names")
    parser.add_argument("--json", default=None, help="also write the rows to this JSON file")
    args = parser.parse_args()
    names = sorted(p.stem.removeprefix("bench_") for p in Path(__file__).parent.glob("bench_*.py"))
    if args.only:
        names = [n for n in names if n in args.only]
    rows: list[Row] = []
    for name in names:
        module = importlib.import_module(f"bench_{name}")
        t0 = time.perf_counter()
        rows.extend(module.run(args.quick))
        print(f"[{name}: {time.perf_counter() - t0:.1f} s]", file=sys.stderr)
    header = (
        f"{time.strftime('%Y-%m-%d')} · {platform.node()} · "
        f"{platform.processor() or platform.machine()} · Python {platform.python_version()}"
    )
    print(header)
    print(format_table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps([r.__dict__ for r in rows], indent=2))
    return 0 if all(r.passed is not False for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
