"""Helpers shared by the CLI subcommand modules."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from dmp_teach.errors import DmpTeachError

DB_ENV_VAR = "DMP_TEACH_DB"


def add_db_option(parser: argparse.ArgumentParser) -> None:
    """``--db PATH``: the library file (default: $DMP_TEACH_DB, else the user data dir)."""
    parser.add_argument(
        "--db",
        metavar="PATH",
        default=None,
        help=f"library database file (default: ${DB_ENV_VAR}, else the user data directory)",
    )


def parse_floats(text: str, what: str) -> np.ndarray:
    """Parse ``"0.1,0.2,-0.3"`` into a float array; a clear error names ``what``."""
    try:
        values = [float(v) for v in text.split(",") if v.strip() != ""]
    except ValueError as exc:
        raise DmpTeachError(
            f"{what} must be comma-separated numbers like 0.1,-0.2,0.3 (got {text!r})"
        ) from exc
    if not values:
        raise DmpTeachError(f"{what} is empty; give comma-separated numbers like 0.1,-0.2")
    return np.asarray(values, dtype=float)


def print_json(obj: Any) -> None:
    """Print ``obj`` as indented JSON on stdout."""
    json.dump(obj, sys.stdout, indent=2, default=_json_default)
    sys.stdout.write("\n")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)
