"""`dmp-teach completion bash|zsh`: the scripts complete commands, options and library DMP ids.

The bash script is run for real: a bash subprocess sources it, sets ``COMP_WORDS`` /
``COMP_CWORD`` as readline does, calls the completion function and prints ``COMPREPLY``. Its
``dmp-teach`` is this interpreter's (a shell function running ``python -m dmp_teach``).
"""

from __future__ import annotations

import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.dmp import DMP
from dmp_teach.storage import Library

ROOT = Path(__file__).resolve().parents[1]


def _script(capsys: pytest.CaptureFixture[str], shell: str) -> str:
    assert main(["completion", shell]) == 0
    return capsys.readouterr().out


def _library(path: Path, names: list[str]) -> None:
    t = np.linspace(0.0, 1.0, 200)
    with Library.open(path) as lib:
        for i, name in enumerate(names):
            dmp = DMP.fit(t, np.c_[np.sin(t + i), np.cos(t)], n_basis=5)
            lib.add_dmp(dmp, name=name, origin="demonstration")


def _complete(
    script: Path, words: list[str], env: dict[str, str] | None = None, cword: int = -1
) -> list[str]:
    """COMPREPLY of the bash completion for the command line ``words``, the cursor in word
    ``cword`` (default: the last)."""
    line = " ".join(shlex.quote(w) for w in words)
    program = f"""
        dmp-teach() {{ {shlex.quote(sys.executable)} -m dmp_teach "$@"; }}
        source {shlex.quote(str(script))}
        COMP_WORDS=({line}); COMP_CWORD={cword % len(words)}
        COMP_LINE={shlex.quote(" ".join(words))}; COMP_POINT=${{#COMP_LINE}}
        _shtab_dmp_teach
        printf '%s\\n' "${{COMPREPLY[@]}}"
    """
    done = subprocess.run(
        ["bash", "--norc", "--noprofile", "-c", program],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        env={"PATH": "/usr/bin:/bin", "HOME": str(script.parent), **(env or {})},
    )
    assert done.returncode == 0, done.stderr
    return [w for w in done.stdout.splitlines() if w]


@pytest.fixture
def bash_script(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    if shutil.which("bash") is None:
        pytest.skip("bash is not installed here: the bash completion script cannot be run")
    path = tmp_path / "dmp-teach.bash"
    path.write_text(_script(capsys, "bash"))
    return path


def test_bash_completes_commands_and_options(bash_script: Path) -> None:
    commands = _complete(bash_script, ["dmp-teach", ""])
    for name in ("fit", "rollout", "modify", "library", "demo", "experiment", "completion"):
        assert name in commands
    assert _complete(bash_script, ["dmp-teach", "lib"]) == ["library"]
    assert set(_complete(bash_script, ["dmp-teach", "library", "s"])) == {"show", "set"}
    options = _complete(bash_script, ["dmp-teach", "rollout", "--g"])
    assert options == ["--goal"]
    assert "--save" in _complete(bash_script, ["dmp-teach", "fit", "--"])


def test_bash_completes_dmp_ids_from_the_library_of_db(bash_script: Path, tmp_path: Path) -> None:
    mine, other = tmp_path / "mine.sqlite3", tmp_path / "other.sqlite3"
    _library(mine, ["peg", "slot", "hole"])
    _library(other, ["only"])
    assert _complete(bash_script, ["dmp-teach", "library", "show", "--db", str(mine), ""]) == [
        "1",
        "2",
        "3",
    ]
    # --db after the id, the environment, and a prefix
    words = ["dmp-teach", "library", "export", "", "--db", str(other)]
    assert _complete(bash_script, words, cword=3) == ["1"]
    env = {"DMP_TEACH_DB": str(mine)}
    assert _complete(bash_script, ["dmp-teach", "execute", "2"], env) == ["2"]
    assert _complete(bash_script, ["dmp-teach", "modify", "--parent", ""], env) == ["1", "2", "3"]
    # no library there: no words and no error text in the command line
    missing = str(tmp_path / "none.sqlite3")
    assert _complete(bash_script, ["dmp-teach", "library", "show", "--db", missing, ""]) == []


def test_dmp_ids_are_printed_with_names_and_without_the_trash(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "lib.sqlite3"
    _library(db, ["peg", "slot", "gone"])
    with Library.open(db) as lib:
        lib.delete_dmp(3)
    assert main(["completion", "--dmp-ids", "--db", str(db)]) == 0
    assert capsys.readouterr().out == "1\tpeg\n2\tslot\n"
    assert main(["completion", "--dmp-ids", "--db", str(tmp_path / "none")]) == 0
    assert capsys.readouterr() == ("", "")


def test_zsh_script_declares_the_dmp_id_function(capsys: pytest.CaptureFixture[str]) -> None:
    script = _script(capsys, "zsh")
    assert script.startswith("#compdef dmp-teach")
    assert "_dmp_teach_dmp_ids() {" in script
    assert '":DMP id:_dmp_teach_dmp_ids"' in script  # library show ID
    assert "--parent[" in script and "--goal[" in script


def test_zsh_runs_the_script_and_its_dmp_id_function(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    zsh = shutil.which("zsh")
    if zsh is None:
        pytest.skip("zsh is not installed here: the zsh script cannot be run (its text is)")
    script = _script(capsys, "zsh")
    check = subprocess.run([zsh, "-n", "-c", script], capture_output=True, text=True)
    assert check.returncode == 0, check.stderr
    # the id function, run with the words of `library show --db LIB ` (_describe stubbed)
    _library(tmp_path / "lib.sqlite3", ["peg: v2", "slot"])
    (tmp_path / "c.zsh").write_text(script)
    source = shlex.quote(str(tmp_path / "c.zsh"))
    program = f"""
        dmp-teach() {{ {shlex.quote(sys.executable)} -m dmp_teach "$@"; }}
        eval "$(sed -n '/^_dmp_teach_dmp_ids() {{/,/^}}/p' {source})"
        _describe() {{ print -rl -- "${{(@P)${{@[-1]}}}}"; }}
        words=(dmp-teach library show --db {shlex.quote(str(tmp_path / "lib.sqlite3"))} "")
        _dmp_teach_dmp_ids
    """
    done = subprocess.run([zsh, "-f", "-c", program], capture_output=True, text=True, cwd=ROOT)
    assert done.stdout.splitlines() == ["1:peg\\: v2", "2:slot"], done.stderr


def test_completion_without_a_shell_says_what_to_give(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["completion"]) == 2
    assert "name the shell: dmp-teach completion bash (or zsh)" in capsys.readouterr().err
