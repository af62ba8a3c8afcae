"""The core names API parameters; the CLI words them as its own options."""

from __future__ import annotations

import argparse

from dmp_teach.cli import build_parser, explain_error, flag_for
from dmp_teach.errors import DmpTeachError, InvalidParameters


def _args(argv: list[str]) -> tuple[argparse.ArgumentParser, argparse.Namespace]:
    parser = build_parser()
    return parser, parser.parse_args(argv)


def test_param_is_kept_and_optional() -> None:
    assert DmpTeachError("plain").param is None
    exc = InvalidParameters("tau must be positive", param="tau")
    assert exc.param == "tau" and str(exc) == "tau must be positive"


def test_flag_of_the_running_subcommand_is_named() -> None:
    parser, args = _args(["rollout", "x.json", "-o", "y.csv", "--tau", "2"])
    assert flag_for("tau", parser, args) == "--tau"
    assert flag_for("no_such_parameter", parser, args) is None
    line = explain_error(InvalidParameters("tau must be positive", param="tau"), parser, args)
    assert line == "tau must be positive (option --tau)"


def test_declared_alias_and_no_duplicate_flag() -> None:
    parser, args = _args(["rollout", "x.json", "-o", "y.csv"])
    args.param_flags = {"n_basis": "--basis"}
    assert flag_for("n_basis", parser, args) == "--basis"
    exc = InvalidParameters("bad --basis value", param="n_basis")
    assert explain_error(exc, parser, args) == "bad --basis value"


def test_a_valued_option_not_given_is_named_as_the_way_to_choose_another() -> None:
    """An error about a default (the library in the user data directory) must not read as if
    the option had been given; one that was given (also abbreviated) is named plainly, and so
    is a switch (``--force``: the option that would change it)."""
    exc = DmpTeachError("no library at /home/x/library.sqlite3", param="path")
    for given, wording in (
        ([], "(option --db chooses another)"),
        (["--db", "y.sqlite3"], "(option --db)"),
        (["--db=y.sqlite3"], "(option --db)"),
        (["--d", "y.sqlite3"], "(option --db)"),
    ):
        argv = ["library", "show", "1", *given]
        parser, args = _args(argv)
        assert explain_error(exc, parser, args).endswith(wording), given
    argv = ["fit", "demo.csv", "-o", "x.json"]
    parser, args = _args(argv)
    switch = DmpTeachError("x.json exists", param="force")
    assert explain_error(switch, parser, args) == "x.json exists (option --force)"
