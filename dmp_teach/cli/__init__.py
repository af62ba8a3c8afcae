"""The ``dmp-teach`` command line.

With no subcommand it opens the operator TUI on the simulated cell. Subcommands:

* ``fit``, ``rollout``, ``modify`` — DMPs from/to CSV and JSON files (:mod:`.files`)
* ``library ...`` — the DMP library (:mod:`.library`)
* ``sim ...`` — the MuJoCo cell: pictures (:mod:`.sim`)
* ``demo``, ``experiment`` — the headless teaching loop and the paper's experiment (:mod:`.runs`)

Every subcommand module has ``register(subparsers)`` which adds its parsers and sets
``func=<callable(args) -> int>`` as the parser default. A :class:`~dmp_teach.errors.DmpTeachError`
becomes one line on stderr and exit status 2; anything else is a bug and shows a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from dmp_teach import __version__
from dmp_teach.cli.common import PipeSafeStream
from dmp_teach.errors import DmpTeachError

_COMMAND_MODULES = ("files", "library", "sim", "runs", "tui")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (subcommands registered by their modules)."""
    parser = argparse.ArgumentParser(
        prog="dmp-teach",
        description=(
            "Teach a robot arm by demonstration and correct what it learned (DMPs, "
            "Karlsson et al. ICRA 2017). With no subcommand: the operator TUI."
        ),
    )
    parser.add_argument("--version", action="version", version=f"dmp-teach {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMAND_MODULES:
        module = importlib.import_module(f"dmp_teach.cli.{name}")
        module.register(sub, parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``dmp-teach`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    saved = sys.stdout, sys.stderr
    for name in ("stdout", "stderr"):  # a closed pipe must not abort a command half-way
        stream = getattr(sys, name)
        if stream is not None and not stream.isatty():
            setattr(sys, name, PipeSafeStream(stream))
    try:
        return int(func(args) or 0)
    except DmpTeachError as exc:
        print(f"dmp-teach: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dmp-teach: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    finally:
        sys.stdout, sys.stderr = saved


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
