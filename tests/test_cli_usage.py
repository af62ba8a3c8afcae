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
