"""The ``dmp-teach`` command line.

With no subcommand it opens the operator TUI on the simulated cell. Subcommands:

* ``fit``, ``rollout``, ``modify`` — DMPs from/to CSV and JSON files (:mod:`.files`)
* ``library ...`` — the DMP library (:mod:`.library`)
* ``sim ...`` — the MuJoCo cell: pictures (:mod:`.sim`)
* ``completion bash|zsh`` — a shell completion script (:mod:`.completion`)
* ``demo``, ``experiment`` — the headless teaching loop (:mod:`.demo`) and the paper's experiment
  (:mod:`.experiment`), registered by :mod:`.runs`

Every subcommand module has ``register(subparsers)`` which adds its parsers and sets
``func=<callable(args) -> int>`` as the parser default. A :class:`~dmp_teach.errors.DmpTeachError`
becomes one line on stderr and exit status 2; anything else is a bug and shows a traceback.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import re
import sys
from collections.abc import Sequence
from typing import NoReturn

from dmp_teach import __version__
from dmp_teach.cli.common import PipeSafeStream
from dmp_teach.errors import DmpTeachError, interrupted_by_ctrl_c

_COMMAND_MODULES = ("files", "library", "sim", "runs", "tui", "robot", "completion")


#: The words being parsed and the top-level options (for the hints of :class:`_Parser`; set by
#: :func:`main`).
_ARGV: list[str] = []
_ROOT_OPTIONS: list[str] = []


class _Parser(argparse.ArgumentParser):
    """argparse's parser whose usage errors name what was probably meant: a mistyped
    command (``lbrary`` → ``did you mean library?``), and a mistyped option even when a required
    argument is reported first (``rollout d.json --goall 1`` without ``-o``)."""

    def error(self, message: str) -> NoReturn:
        hints = []
        choice = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if choice:
            options = re.findall(r"'([^']*)'", choice.group(2))
            close = difflib.get_close_matches(choice.group(1), options, n=1, cutoff=0.6)
            hints += [f"did you mean {close[0]}?"] if close else []
        elif "arguments are required" in message:
            known = {s for action in self._actions for s in action.option_strings}
            known |= set(_ROOT_OPTIONS)  # given before the command
            typos = [w for w in _ARGV if w.startswith("--") and w.split("=", 1)[0] not in known]
            if typos:
                hints.append("unrecognized arguments: " + " ".join(typos))
                hints += [f"did you mean {s}?" for s in map(self._suggest, typos) if s]
        super().error("; ".join([message, *hints]))

    def _suggest(self, word: str) -> str | None:
        return suggest_option(word, self)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (subcommands registered by their modules)."""
    parser = _Parser(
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


def _command_parser(
    parser: argparse.ArgumentParser, args: argparse.Namespace
) -> argparse.ArgumentParser:
    """The (sub)parser of the command ``args`` came from (``library set`` → its own parser)."""
    while True:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        chosen = getattr(args, subs[0].dest, None) if subs and subs[0].dest else None
        if not subs or chosen is None or chosen not in subs[0].choices:
            return parser
        parser = subs[0].choices[chosen]


def flag_for(param: str, parser: argparse.ArgumentParser, args: argparse.Namespace) -> str | None:
    """The option of the running command that sets API parameter ``param``, if it has one.

    An option whose ``dest`` is the parameter's name matches; a command whose option has another
    name declares it with ``set_defaults(param_flags={"n_basis": "--basis"})``.
    """
    declared = getattr(args, "param_flags", None) or {}
    if param in declared:
        return str(declared[param])
    for action in _command_parser(parser, args)._actions:
        if action.dest == param and action.option_strings:
            return max(action.option_strings, key=len)
    return None


def explain_error(
    exc: DmpTeachError, parser: argparse.ArgumentParser, args: argparse.Namespace
) -> str:
    """The line printed for ``exc``: its message, plus the option that sets ``exc.param``."""
    text = str(exc)
    param = getattr(exc, "param", None)
    flag = flag_for(param, parser, args) if param else None
    if flag and flag not in text:
        if _default_used(flag, parser, args):
            # e.g. the library in the user data directory: not a value the user gave
            text = f"{text} (option {flag} chooses another)"
        else:
            text = f"{text} (option {flag})"
    return text


def _default_used(flag: str, parser: argparse.ArgumentParser, args: argparse.Namespace) -> bool:
    """Whether ``flag`` is an option with a default of its own (declared by the command in
    ``set_defaults(flags_with_a_default=...)``: ``--db``, the library in the user data
    directory) and ``args`` holds that default (not given, or given as it)."""
    if flag not in (getattr(args, "flags_with_a_default", None) or ()):
        return False
    for command in (_command_parser(parser, args), parser):
        for action in command._actions:
            if flag in action.option_strings:
                return bool(getattr(args, action.dest, None) == action.default)
    return False


def suggest_option(word: str, parser: argparse.ArgumentParser) -> str | None:
    """The option of ``parser`` nearest to the unknown ``word`` (``--goall`` → ``--goal``)."""
    if not word.startswith("-"):
        return None
    flag = word.split("=", 1)[0]
    options = [s for action in parser._actions for s in action.option_strings]
    close = difflib.get_close_matches(flag, options, n=1, cutoff=0.6)
    return close[0] if close else None


def reject_unknown(
    parser: argparse.ArgumentParser, args: argparse.Namespace, extras: Sequence[str]
) -> NoReturn:
    """Words no option took: the usage of the command they were given to (not the top-level
    one) and the nearest option, then exit 2 (argparse's own way)."""
    command = _command_parser(parser, args)
    message = "unrecognized arguments: " + " ".join(extras)
    hints = [f"did you mean {s}?" for s in (suggest_option(w, command) for w in extras) if s]
    command.error("; ".join([message, *hints]))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``dmp-teach`` console script."""
    saved = sys.stdout, sys.stderr
    parser: argparse.ArgumentParser | None = None
    args: argparse.Namespace | None = None
    try:
        parser = build_parser()
        _ARGV[:] = list(sys.argv[1:] if argv is None else argv)
        _ROOT_OPTIONS[:] = [s for action in parser._actions for s in action.option_strings]
        args, extras = parser.parse_known_args(argv)
        if extras:
            reject_unknown(parser, args, extras)
        func = getattr(args, "func", None)
        if func is None:
            parser.print_help()
            return 2
        for name in ("stdout", "stderr"):  # a closed pipe must not abort a command half-way
            stream = getattr(sys, name)
            if stream is not None and not stream.isatty():
                setattr(sys, name, PipeSafeStream(stream))
        return int(func(args) or 0)
    except DmpTeachError as exc:
        # one line, whatever the message echoes (file names, CSV headers): no raw control
        # character reaches the terminal (a newline would split the line, ESC recolour it)
        from dmp_teach.storage.text import printable

        known = parser is not None and args is not None
        text = explain_error(exc, parser, args) if known else str(exc)  # type: ignore[arg-type]
        print(f"dmp-teach: error: {printable(text)}", file=sys.stderr)
        return 2
    except MemoryError:  # only with --force past the limits (docs/limits.md), or a tiny machine
        print(
            "dmp-teach: error: out of memory: the inputs or options ask for more memory than "
            "this machine has (nothing was written; limits: docs/limits.md)",
            file=sys.stderr,
        )
        return 2
    except (KeyboardInterrupt, ImportError) as exc:  # Ctrl-C, also inside an import
        if not interrupted_by_ctrl_c(exc):
            raise
        print("dmp-teach: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    finally:
        sys.stdout, sys.stderr = saved


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
