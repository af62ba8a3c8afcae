"""Architecture rules, read from the source of every module (imports inside functions and
``TYPE_CHECKING`` blocks count too): the headless core imports without textual; layers import
downwards; nothing above the simulator names it except the robot factory; no import cycles.

The layers, bottom up (``+ leaves`` = :data:`LEAVES`)::

    errors, fsutil                  leaves (fsutil: errors only)
    dmp                             errors, fsutil
    robot, rosbag                   leaves + dmp
    storage                         leaves + dmp
    sim                             leaves + dmp + robot
    robots                          the robot factory: may name sim
      robots.streaming              leaves + dmp + robot (shared by the real-arm drivers)
      robots.franka                 never sim or above; the only importer of franky
    workflow, ui, cli               never sim; workflow never ui/cli; ui never cli
    study                           above workflow: workflow never imports it; it never ui/cli
      study.executors               the only importer of ray (an extra), inside a function
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest

import dmp_teach

PACKAGE = "dmp_teach"
ROOT = Path(dmp_teach.__file__).resolve().parent
CORE = [
    "dmp_teach.dmp",
    "dmp_teach.storage",
    "dmp_teach.sim",
    "dmp_teach.workflow",
    "dmp_teach.study",
]

LEAVES = ("dmp_teach.errors", "dmp_teach.fsutil")
#: layer -> the only layers of ours it may import (besides itself)
ALLOWED: dict[str, tuple[str, ...]] = {
    "dmp_teach.errors": (),
    "dmp_teach.fsutil": ("dmp_teach.errors",),
    "dmp_teach.dmp": LEAVES,
    "dmp_teach.robot": (*LEAVES, "dmp_teach.dmp"),
    "dmp_teach.rosbag": (*LEAVES, "dmp_teach.dmp"),
    "dmp_teach.storage": (*LEAVES, "dmp_teach.dmp"),
    "dmp_teach.sim": (*LEAVES, "dmp_teach.dmp", "dmp_teach.robot"),
}
#: streaming a reference to a real arm and recording it: for any driver, so no driver's code
ALLOWED["dmp_teach.robots.streaming"] = (*LEAVES, "dmp_teach.dmp", "dmp_teach.robot")
#: the one path of each teaching step: numerics only (every front end calls it)
ALLOWED["dmp_teach.workflow.steps"] = (*LEAVES, "dmp_teach.dmp")
#: front ends that fit or correct: only through dmp_teach.workflow.steps
STEP_USERS = (
    "dmp_teach.cli.files",
    "dmp_teach.cli.saving",
    "dmp_teach.workflow.automatic",
    "dmp_teach.workflow.recompute",
)
#: layer -> layers it must never import
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "dmp_teach.workflow": ("dmp_teach.ui", "dmp_teach.cli", "dmp_teach.study"),
    "dmp_teach.study": ("dmp_teach.ui", "dmp_teach.cli"),
    "dmp_teach.robots": ("dmp_teach.ui", "dmp_teach.cli"),
    "dmp_teach.robots.franka": (
        "dmp_teach.sim",
        "dmp_teach.robots.sim",
        "dmp_teach.workflow",
        "dmp_teach.study",
        "dmp_teach.ui",
        "dmp_teach.cli",
    ),
    "dmp_teach.ui": ("dmp_teach.cli", "dmp_teach.study"),
}
#: only these layers may import the simulator (everything else goes through the factory)
SIM_USERS = ("dmp_teach.sim", "dmp_teach.robots")
#: only these layers may import textual
TEXTUAL_USERS = ("dmp_teach.ui",)


def _within(module: str, layer: str) -> bool:
    return module == layer or module.startswith(layer + ".")


@cache
def modules() -> dict[str, Path]:
    """Every module of the package by dotted name (packages by their ``__init__``)."""
    found = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(tree: ast.Module) -> list[tuple[ast.Import | ast.ImportFrom, str]]:
    """Every import statement with where it runs: ``"module"`` (at import time), ``"function"``
    (deferred into a function body) or ``"type"`` (under ``if TYPE_CHECKING:``, never run)."""
    found: list[tuple[ast.Import | ast.ImportFrom, str]] = []

    def visit(node: ast.AST, where: str) -> None:
        for child in ast.iter_child_nodes(node):
            here = where
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                here = "function" if where == "module" else where
            elif isinstance(child, ast.If) and _is_type_checking(child):
                for sub in child.body:
                    visit_one(sub, "type")
                for sub in child.orelse:
                    visit_one(sub, where)
                continue
            visit_one(child, here)

    def visit_one(node: ast.AST, where: str) -> None:
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.append((node, where))
        else:
            visit(node, where)

    visit(tree, "module")
    return found


@cache
def imports() -> dict[str, tuple[tuple[str, int, str], ...]]:
    """module -> every (imported module, line, where it runs) anywhere in its source.

    ``from pkg import name`` counts as importing ``pkg.name`` when that is a module, else
    ``pkg``; relative imports are resolved. Third-party modules appear by their full name.
    ``where`` is ``"module"``, ``"function"`` or ``"type"`` (see :func:`_import_nodes`).
    """
    known = modules()
    graph: dict[str, tuple[tuple[str, int, str], ...]] = {}
    for name, path in known.items():
        is_package = path.name == "__init__.py"
        found: list[tuple[str, int, str]] = []
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for node, where in _import_nodes(tree):
            if isinstance(node, ast.Import):
                found += [(alias.name, node.lineno, where) for alias in node.names]
                continue
            base = node.module or ""
            if node.level:
                anchor = name.split(".")
                anchor = anchor[: len(anchor) - node.level + (1 if is_package else 0)]
                base = ".".join([*anchor, *([base] if base else [])])
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.append((sub if sub in known else base, node.lineno, where))
        graph[name] = tuple(found)
    return graph


def _edges_from(layer: str) -> list[tuple[str, str, int]]:
    return [
        (src, dst, line)
        for src, targets in imports().items()
        if _within(src, layer)
        for dst, line, _ in targets
    ]


def _where(src: str, line: int) -> str:
    return f"{modules()[src].relative_to(ROOT.parent)}:{line}"


def test_the_import_reader_sees_imports_inside_functions() -> None:
    """The rules below would be blind without this: ``cli/tui.py`` imports ``dmp_teach.ui``
    only inside ``build_app``."""
    assert ("dmp_teach.ui", "dmp_teach.cli.tui") in {
        (dst, src) for src, dst, _ in _edges_from("dmp_teach.cli")
    }
    assert set(ALLOWED) | set(FORBIDDEN) >= {"dmp_teach.dmp", "dmp_teach.ui"}


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_low_layers_import_only_what_they_may(layer: str) -> None:
    allowed = (layer, *ALLOWED[layer])
    bad = [
        f"{_where(src, line)} imports {dst}"
        for src, dst, line in _edges_from(layer)
        if _within(dst, PACKAGE) and dst != PACKAGE and not any(_within(dst, a) for a in allowed)
    ]
    assert bad == [], f"{layer} may import only {', '.join(allowed)}"


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_upper_layers_do_not_import_upwards(layer: str) -> None:
    bad = [
        f"{_where(src, line)} imports {dst}"
        for src, dst, line in _edges_from(layer)
        if any(_within(dst, f) for f in FORBIDDEN[layer])
    ]
    assert bad == []


def test_only_the_robot_factory_imports_the_simulator() -> None:
    bad = [
        f"{_where(src, line)} imports {dst}"
        for src, targets in imports().items()
        if not any(_within(src, user) for user in SIM_USERS)
        for dst, line, _ in targets
        if _within(dst, "dmp_teach.sim")
    ]
    assert bad == [], "above sim, get the robot (and its capabilities) from dmp_teach.robots"


def test_only_the_franka_driver_imports_franky() -> None:
    """franky is the Franka's client: the shared streaming module and the rest never name it."""
    found = [
        (src, dst)
        for src, targets in imports().items()
        for dst, _, _ in targets
        if _within(dst, "franky")
    ]
    assert found, "the import reader should see franka/support.py's deferred import"
    bad = [
        f"{src} imports {dst}" for src, dst in found if not _within(src, "dmp_teach.robots.franka")
    ]
    assert bad == []


def test_only_the_study_executors_import_ray_and_only_when_it_runs() -> None:
    """Ray is an extra (``pip install 'dmp-teach[ray]'``): one module names it, inside a
    function, so that every command runs without it."""
    found = [
        (src, dst, where)
        for src, targets in imports().items()
        for dst, _, where in targets
        if _within(dst, "ray")
    ]
    assert found, "the import reader should see study/executors.py's deferred import"
    assert {(src, where) for src, _, where in found} == {("dmp_teach.study.executors", "function")}


def test_only_the_ui_imports_textual() -> None:
    bad = [
        f"{_where(src, line)} imports {dst}"
        for src, targets in imports().items()
        if not any(_within(src, user) for user in TEXTUAL_USERS)
        for dst, line, _ in targets
        if _within(dst, "textual")
    ]
    assert bad == []


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_cycle_finder_finds_a_cycle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def _graph(kinds: set[str]) -> dict[str, set[str]]:
    return {
        src: {dst for dst, _, kind in targets if kind in kinds and dst in modules() and dst != src}
        for src, targets in imports().items()
    }


def test_the_import_reader_tells_where_an_import_runs() -> None:
    kinds = {(dst, kind) for dst, _, kind in imports()["dmp_teach.ui.screens"]}
    assert ("dmp_teach.ui.keys", "module") in kinds
    tree = ast.parse(
        "import a\nif TYPE_CHECKING:\n    import b\ndef f():\n    import c\n"
        "class K:\n    def g(self):\n        if TYPE_CHECKING:\n            import d\n"
    )
    found = [(n.names[0].name, where) for n, where in _import_nodes(tree)]
    assert found == [("a", "module"), ("b", "type"), ("c", "function"), ("d", "type")]


def test_no_import_cycles_between_modules() -> None:
    """No cycle among the imports that run (at import time or inside functions); and no
    cycle at all, type-only imports included, that is dodged by deferring an import into a
    function -- that is how ``ui/app.py`` <-> ``ui/screens.py`` used to hide. A module split
    off a class may name the class back for types only (``if TYPE_CHECKING:``), while the
    class imports it at the top: that is not a cycle at run time and needs no trick."""
    assert _cycles(_graph({"module", "function"})) == []
    deferred = _graph({"function"})
    dodged = [
        c
        for c in _cycles(_graph({"module", "function", "type"}))
        if any(dst in deferred[src] for src in c for dst in c)
    ]
    assert dodged == []


@pytest.mark.parametrize("module", [*CORE, "dmp_teach.robot", "dmp_teach.errors"])
def test_core_imports_without_textual(module: str) -> None:
    code = (
        "import importlib, json, sys\n"
        f"importlib.import_module({module!r})\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] == 'textual')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout
    assert json.loads(out.strip().splitlines()[-1]) == []


def test_the_front_ends_fit_and_correct_through_the_steps() -> None:
    """``fit``, ``modify``, the session and ``recompute`` reach the engine's fit and
    correction only through :mod:`dmp_teach.workflow.steps` (same trimming, same defaults)."""
    engine = {"correct", "fit_primitive", "trim_rest", "fit_trajectory"}
    bad = []
    for name in STEP_USERS:
        tree = ast.parse(modules()[name].read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("dmp_teach.dmp"):
                bad += [
                    f"{name}:{node.lineno} imports {a.name}" for a in node.names if a.name in engine
                ]
            elif isinstance(node, ast.Attribute) and node.attr == "fit_trajectory":
                bad.append(f"{name}:{node.lineno} calls .{node.attr}")
    assert bad == []
    assert all(
        any(dst == "dmp_teach.workflow.steps" for dst, _, _ in imports()[name])
        for name in STEP_USERS
    )


def test_the_front_ends_that_execute_plan_the_reference_through_one_step() -> None:
    """The session's evaluation and ``dmp-teach execute`` get the reference (rollout, start,
    speed, limit check) from :mod:`dmp_teach.workflow.execution`, not each their own."""
    for name in ("dmp_teach.cli.robot", "dmp_teach.workflow.session"):
        targets = {dst for dst, _, _ in imports()[name]}
        assert "dmp_teach.workflow.execution" in targets, name
        assert "dmp_teach.workflow.limits" not in targets, name


#: the longest module a person reads in one sitting (docs/DESIGN.md, "How we work")
MAX_MODULE_LINES = 700


def test_no_module_is_longer_than_a_sitting() -> None:
    """Issue 21's structure rule: every module of the package is at most
    :data:`MAX_MODULE_LINES` lines (split by responsibility when it grows past)."""
    long = {
        str(path.relative_to(ROOT.parent)): n
        for path in sorted(ROOT.rglob("*.py"))
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"
