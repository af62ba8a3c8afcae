"""Explicit contexts, read from the source: what a front end asks of a robot is a capability
protocol of ``dmp_teach.robot`` (``isinstance(robot, SupportsX)``), never an attribute looked up
by name."""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

import dmp_teach
from dmp_teach.cli.robot import _arm_figures
from dmp_teach.robot import SupportsExecutionReport

ROOT = Path(dmp_teach.__file__).resolve().parent


def _name_lookups(path: Path) -> list[str]:
    """``getattr(x, "name")`` / ``hasattr(x, "name")`` calls with a constant name."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        f"{path.relative_to(ROOT.parent)}:{node.lineno} {node.func.id}(..., {node.args[1].value!r})"
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in ("getattr", "hasattr")
        and len(node.args) >= 2
        and isinstance(node.args[1], ast.Constant)
    ]


def test_the_robot_commands_ask_capabilities_not_attributes_by_name() -> None:
    assert _name_lookups(ROOT / "cli" / "robot.py") == []


@dataclass
class _Settled:
    time_s: float = 0.42


@dataclass
class _MovedButNeverExecuted:
    """A real arm that moved to the start but whose execution left no report."""

    last_execution: None = None
    last_settling: _Settled | None = None


def test_the_settling_time_is_reported_without_an_execution_report() -> None:
    robot = _MovedButNeverExecuted(last_settling=_Settled())
    assert isinstance(robot, SupportsExecutionReport)
    assert _arm_figures(robot) == {"arm": {"settle_s": 0.42}}  # was a KeyError on "arm"
    assert _arm_figures(_MovedButNeverExecuted()) == {}


def _private_members(path: Path, cls: str) -> set[str]:
    """The private names a class defines: its ``_methods`` and the ``self._attributes`` its
    methods assign."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    (node,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls]
    names = {
        item.name
        for item in node.body
        if isinstance(item, ast.FunctionDef) and item.name.startswith("_")
    }
    for sub in ast.walk(node):
        if (
            isinstance(sub, ast.Attribute)
            and isinstance(sub.ctx, ast.Store)
            and isinstance(sub.value, ast.Name)
            and sub.value.id == "self"
        ):
            names.add(sub.attr)
    return {n for n in names if n.startswith("_") and not n.startswith("__")}


def _reach_ins(path: Path, private: set[str]) -> list[str]:
    """``x._name`` with a session's private ``_name`` on anything but ``self`` / ``cls``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        f"{path.relative_to(ROOT.parent)}:{node.lineno} .{node.attr}"
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute)
        and node.attr in private
        and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))
    ]


def test_no_module_but_the_sessions_own_reaches_into_its_private_members() -> None:
    session_file = ROOT / "workflow" / "session.py"
    private = _private_members(session_file, "TeachingSession")
    assert {"_store", "_log", "_fire", "_set_dmp", "_machine"} <= private  # the reader sees them
    bad = [
        hit
        for path in sorted(ROOT.rglob("*.py"))
        if path != session_file
        for hit in _reach_ins(path, private)
        # other classes' own members of the same name, reached through their own self
    ]
    assert bad == [], "use the session's StepContext (workflow/context.py) or its public API"


def _any_typed_libraries(path: Path) -> list[str]:
    """Where the library is typed ``Any`` (or not at all): a parameter or an annotated
    attribute named ``library``/``lib``, and a ``Callable[[Any], ...]`` first parameter of a
    function named for the library (``library_call(fn, ...)``: it types the
    ``lambda library: ...`` its callers pass; a lambda's own parameters cannot be annotated,
    so they are not counted)."""
    return _any_typed_in(path.read_text(encoding="utf-8"), str(path.relative_to(ROOT.parent)))


def _any_typed_in(source: str, where: str) -> list[str]:
    tree = ast.parse(source)
    lambda_args = {
        id(a) for node in ast.walk(tree) if isinstance(node, ast.Lambda) for a in node.args.args
    }
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and "library" in node.name:
            params = [a for a in node.args.args if a.arg not in ("self", "cls")]
            for a in params[:1]:  # the function called with the library
                if a.annotation is not None and ast.unparse(a.annotation).replace(
                    "typing.", ""
                ).startswith("Callable[[Any"):
                    found.append(f"{where}:{a.lineno} {a.arg}")
        named = (
            isinstance(node, ast.arg)
            and node.arg in ("library", "lib")
            and id(node) not in lambda_args
        ) or (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Attribute)
            and node.target.attr in ("library", "lib")
        )
        if not named:
            continue
        annotation = node.annotation  # type: ignore[union-attr]
        if annotation is None or ast.unparse(annotation) in ("Any", "typing.Any"):
            found.append(f"{where}:{node.lineno}")
    return found


def test_the_any_scan_sees_an_any_typed_library() -> None:
    """The scan below would pass blind without this: every way the library was typed ``Any``
    before (ui/library_view.py, ui/app.py's ``library_call``) is found; a lambda is not."""
    sample = (
        "from typing import Any, Callable\n"
        "def list_rows(library: Any) -> None: ...\n"
        "def untyped(lib): ...\n"
        "def library_call(fn: Callable[[Any], Any]) -> None: ...\n"
        "f = lambda library: library\n"
        "def fine(library: 'LibraryStore') -> None: ...\n"
    )
    hits = _any_typed_in(sample, "sample.py")
    assert sorted(h.rsplit(":", 1)[1] for h in hits) == ["2", "3", "4 fn"]


@pytest.mark.parametrize("layer", ["workflow", "ui"])
def test_the_library_is_typed_by_its_protocol_not_any(layer: str) -> None:
    bad = [
        hit for path in sorted((ROOT / layer).rglob("*.py")) for hit in _any_typed_libraries(path)
    ]
    assert bad == [], "type the library as dmp_teach.storage.LibraryStore"


def _self_casts(source: str, where: str) -> list[str]:
    """``cast(T, self)`` / ``typing.cast(T, self)``: a mixin claiming to be the whole class."""
    tree = ast.parse(source)
    return [
        f"{where}:{node.lineno} {ast.unparse(node)}"
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and (
            (isinstance(node.func, ast.Name) and node.func.id == "cast")
            or (isinstance(node.func, ast.Attribute) and node.func.attr == "cast")
        )
        and len(node.args) == 2
        and isinstance(node.args[1], ast.Name)
        and node.args[1].id == "self"
    ]


def test_the_cast_scan_sees_a_cast_of_self() -> None:
    sample = (
        "import typing\n"
        "from typing import cast\n"
        "class M:\n"
        "    def a(self): return cast('SimRobot', self)\n"
        "    def b(self): return typing.cast(SimRobot, self)\n"
        "    def c(self, x): return cast(int, x)\n"
    )
    assert [h.split()[0] for h in _self_casts(sample, "m.py")] == ["m.py:4", "m.py:5"]


def test_no_sim_mixin_casts_self_to_the_robot() -> None:
    """The sim mixins declare what they use of the robot (or hand over only that); the
    capabilities that pass the whole robot on are :class:`SimRobot`'s own methods."""
    bad = [
        hit
        for path in sorted((ROOT / "sim").rglob("*.py"))
        for hit in _self_casts(path.read_text(encoding="utf-8"), str(path.relative_to(ROOT)))
    ]
    assert bad == []
