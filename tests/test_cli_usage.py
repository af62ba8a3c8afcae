"""A typo'd option: the subcommand's own usage and the nearest option."""

from __future__ import annotations

import pytest

from dmp_teach.cli import main


def test_a_typo_names_the_subcommand_and_the_option_meant(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["rollout", "dmp.json", "-o", "out.csv", "--goall", "0.1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: dmp-teach rollout")
    assert "unrecognized arguments: --goall 0.1; did you mean --goal?" in err


def test_a_word_like_no_option_gets_no_suggestion(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["library", "list", "--zzzzzz"])
    err = capsys.readouterr().err
    assert err.startswith("usage: dmp-teach library list")
    assert "unrecognized arguments: --zzzzzz" in err and "did you mean" not in err


def test_a_typo_is_named_even_when_a_required_option_is_missing(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["rollout", "dmp.json", "--goall", "0.1"])  # and no -o
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: dmp-teach rollout")
    assert "required: -o/--output; unrecognized arguments: --goall; did you mean --goal?" in err


def test_top_level_options_are_not_called_typos(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--scenario", "B", "rollout", "dmp.json"])
    err = capsys.readouterr().err
    assert "required: -o/--output" in err and "unrecognized" not in err


@pytest.mark.parametrize(
    ("argv", "hint"),
    [(["lbrary", "list"], "did you mean library?"), (["library", "lst"], "did you mean list?")],
)
def test_a_mistyped_command_gets_the_nearest_one(
    capsys: pytest.CaptureFixture[str], argv: list[str], hint: str
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice" in err and err.rstrip().endswith(hint)
    assert len([line for line in err.splitlines() if "error:" in line]) == 1
