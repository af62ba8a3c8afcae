"""The robot factory (``dmp_teach.robots``): drivers by name, lazy imports, options and the
capabilities a robot declares."""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from dmp_teach.cli import build_parser, main
from dmp_teach.cli.common import robot_from_args
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import DmpTeachError, RobotError
from dmp_teach.robot import (
    JointLimits,
    JointState,
    Robot,
    SupportsRendering,
    SupportsTaskCheck,
    SupportsToolPath,
    SupportsViewer,
    SupportsVirtualOperator,
)
from dmp_teach.robots import (
    RobotDriver,
    RobotOption,
    drivers,
    open_robot,
    register_driver,
    unregister_driver,
)


class TwoJointArm:
    """A minimal robot: the protocol only, no optional capability."""

    def __init__(self, *, host: str, gain: float = 1.0) -> None:
        self.host, self.gain = host, gain
        self._q = np.zeros(2)

    name = "two-joint"
    cell = "bench"
    joint_names = ("a", "b")
    limits = JointLimits(np.full(2, -1.0), np.full(2, 1.0), np.full(2, 2.0))
    control_rate = 100.0

    def read_state(self) -> JointState:
        return JointState(0.0, self._q.copy(), np.zeros(2))

    def reset(self, q: Any = None) -> None:
        self._q = np.zeros(2) if q is None else np.asarray(q, dtype=float)

    def execute(self, reference: Trajectory, *, stop: Any = None, on_tick: Any = None) -> Any:
        return reference

    def start_lead_through(self) -> None: ...

    def recording_sample(self) -> int:
        return -1

    def recording(self) -> None:
        return None

    def stop_lead_through(self) -> Any:
        raise RobotError("not recording")


def open_two_joint(*, host: str, gain: float = 1.0) -> TwoJointArm:
    if host == "unreachable":
        raise RobotError(f"cannot connect to {host}", param="host")
    return TwoJointArm(host=host, gain=gain)


@pytest.fixture
def two_joint() -> Any:
    register_driver(
        RobotDriver(
            "two-joint",
            "a test arm",
            f"{__name__}:open_two_joint",
            options=(RobotOption("host", "address", metavar="HOST"),),
        )
    )
    yield
    unregister_driver("two-joint")


def test_sim_is_the_default_and_has_every_capability() -> None:
    robot = open_robot(scenario="B")
    try:
        assert isinstance(robot, Robot) and robot.cell == "scenario-B"
        for capability in (
            SupportsTaskCheck,
            SupportsToolPath,
            SupportsViewer,
            SupportsVirtualOperator,
            SupportsRendering,
        ):
            assert isinstance(robot, capability), capability.__name__
        assert isinstance(robot, SupportsToolPath)
        kin = robot.tool_kinematics()
        q = np.vstack([robot.read_state().q] * 3)
        tips = kin.positions(q)  # on its own data: the same as the robot's own site now
        assert tips.shape == (3, 3)
        np.testing.assert_allclose(tips[0], robot.site_position("peg_tip"), atol=1e-9)  # type: ignore[attr-defined]
        np.testing.assert_allclose(robot.tool_target(), robot.hole_entry)  # type: ignore[attr-defined]
    finally:
        robot.close()  # type: ignore[attr-defined]


def test_a_registered_driver_opens_with_its_options(two_joint: None) -> None:
    robot = open_robot("two-joint", host="10.0.0.2", gain=None)  # None: the opener's default
    assert isinstance(robot, TwoJointArm) and robot.host == "10.0.0.2" and robot.gain == 1.0
    assert isinstance(robot, Robot)
    assert not isinstance(robot, SupportsToolPath | SupportsViewer | SupportsVirtualOperator)
    with pytest.raises(RobotError, match="does not take the option 'scenario'") as info:
        open_robot("two-joint", host="x", scenario="A")
    assert info.value.param == "scenario"
    with pytest.raises(RobotError, match="cannot connect") as info:
        open_robot("two-joint", host="unreachable")
    assert info.value.param == "host"


def test_unknown_robot_and_duplicate_registration() -> None:
    with pytest.raises(RobotError, match="unknown robot 'nope'; choose one of") as info:
        open_robot("nope")
    assert info.value.param == "robot"
    with pytest.raises(RobotError, match="registered already"):
        register_driver(drivers()["sim"])


def test_a_driver_whose_package_is_missing_is_one_clear_error() -> None:
    register_driver(RobotDriver("ghost", "missing", "dmp_teach_no_such_module:open"))
    try:
        with pytest.raises(RobotError, match="cannot be loaded"):
            open_robot("ghost")
    finally:
        unregister_driver("ghost")


def test_cli_options_come_from_the_registry(two_joint: None) -> None:
    args = build_parser().parse_args(["demo", "--robot", "two-joint", "--host", "h1"])
    assert robot_from_args(args) == ("two-joint", {"host": "h1"})
    args = build_parser().parse_args(["demo", "--scenario", "B"])
    assert robot_from_args(args) == ("sim", {"scenario": "B"})
    args = build_parser().parse_args(["demo", "--host", "h1"])  # --host is not the sim's
    # (the franka driver declares --host too: the message names the first that does)
    with pytest.raises(DmpTeachError, match=r"--host is an option of the \S+ robot, not of sim"):
        robot_from_args(args)
    # the TUI's root options carry a prefix; its robot options parse the same way
    args = build_parser().parse_args(["--robot", "two-joint", "--host", "h2"])
    assert robot_from_args(args, dest_prefix="tui_") == ("two-joint", {"host": "h2"})


def test_cli_error_names_the_option(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["demo", "--scenario", "Z"])
    assert "invalid choice: 'Z'" in capsys.readouterr().err


def test_other_robots_do_not_import_mujoco(two_joint: None) -> None:
    """Opening a robot loads only its own driver; listing scenarios does not load MuJoCo."""
    code = (
        "import json, sys\n"
        "from dmp_teach.robots import RobotDriver, RobotOption, register_driver, open_robot\n"
        "from dmp_teach.robots.sim import scenario_names\n"
        "from dmp_teach.cli import build_parser\n"
        "build_parser()\n"
        "names = scenario_names()\n"
        "register_driver(RobotDriver('two-joint', 'x', 'tests.sim.test_factory:open_two_joint'))\n"
        "open_robot('two-joint', host='h')\n"
        "print(json.dumps([names, sorted(m for m in sys.modules if m.startswith('mujoco'))]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout
    names, loaded = json.loads(out.strip().splitlines()[-1])
    assert names[:2] == ["A", "B"] and loaded == []


def test_the_tui_and_headless_runs_share_the_station(tmp_path: Any) -> None:
    """The TUI's build_app opens its robot, operator and session through open_station."""
    from dmp_teach.cli import tui

    app, close = tui.build_app(robot_options={"scenario": "B"}, db=tmp_path / "t.db", seed=2)
    try:
        header = f"{app.title} — {app.sub_title}"  # what the TUI's header shows
        assert "scenario B (new obstacle)" in header
        assert f"session {app.bridge.session.session_id}" in header
        assert str(tmp_path / "t.db") in header
        assert app.operator_driver is not None and app.operator is not None
        assert app.robot.realtime_factor == 1.0
    finally:
        close()
    for new_session in (False, True):  # resumes that session; --new-session starts another
        again, close_again = tui.build_app(db=tmp_path / "t.db", new_session=new_session)
        try:
            same = again.bridge.session.session_id == app.bridge.session.session_id
            assert same is not new_session
        finally:
            close_again()
