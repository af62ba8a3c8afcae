"""The MuJoCo viewer hook, with ``mujoco.viewer`` replaced by a fake (no display needed).

The fake's ``sync()`` does what MuJoCo's passive viewer does with a mouse drag: it clears
``data.xfrc_applied`` and applies the perturbation with MuJoCo's own ``mjv_applyPerturbForce``
(a critically damped spring pulling the selected body towards ``refselpos``).
"""

from __future__ import annotations

import time
from typing import Any

import mujoco
import numpy as np
import pytest

from dmp_teach.errors import RenderingUnavailable, RobotError
from dmp_teach.sim import SimRobot
from dmp_teach.sim import viewer as viewer_mod


class FakeViewer:
    """What ``launch_passive`` returns: ``sync``, ``is_running``, ``close``; plus a drag."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, **kwargs: Any) -> None:
        self.model, self.data, self.kwargs = model, data, kwargs
        self.syncs = 0
        self.running = True
        self.closed = 0
        self.pert = mujoco.MjvPerturb()
        self.sync_times: list[float] = []

    def drag(self, body: str, offset: np.ndarray) -> None:
        """Ctrl + right-drag ``body`` by ``offset`` (m, world)."""
        bid = self.model.body(body).id
        self.pert.select = bid
        self.pert.active = int(mujoco.mjtPertBit.mjPERT_TRANSLATE)
        self.pert.localpos[:] = 0.0
        self.pert.refpos[:] = self.data.xpos[bid] + offset
        self.pert.refselpos[:] = self.data.xpos[bid] + offset  # where the mouse holds it
        self.pert.localmass = float(self.model.body_subtreemass[bid])  # as mjv_initPerturb
        self.pert.refquat[:] = self.data.xquat[bid]

    def release(self) -> None:
        self.pert.active = 0

    def sync(self) -> None:
        self.syncs += 1
        self.sync_times.append(time.perf_counter())
        self.data.xfrc_applied[:] = 0.0
        mujoco.mjv_applyPerturbForce(self.model, self.data, self.pert)

    def is_running(self) -> bool:
        return self.running

    def close(self) -> None:
        self.closed += 1
        self.running = False


class FakeViewerModule:
    def __init__(self) -> None:
        self.opened: list[FakeViewer] = []

    def launch_passive(self, model: mujoco.MjModel, data: mujoco.MjData, **kw: Any) -> FakeViewer:
        view = FakeViewer(model, data, **kw)
        self.opened.append(view)
        return view


@pytest.fixture
def fake(monkeypatch: pytest.MonkeyPatch) -> FakeViewerModule:
    module = FakeViewerModule()
    monkeypatch.setattr(viewer_mod, "viewer_module", lambda: module)
    monkeypatch.setattr(viewer_mod, "display_problem", lambda: None)
    return module


def test_no_display_is_refused_clearly(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    robot = SimRobot("A")
    with pytest.raises(RenderingUnavailable, match=r"needs a display .*DISPLAY"):
        robot.open_viewer()
    assert robot.viewer is None


def test_a_display_that_cannot_be_opened_is_refused_without_ending_the_process(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("DISPLAY", ":97531")  # no such X server
    robot = SimRobot("A")
    with pytest.raises(RenderingUnavailable, match="needs a display"):
        robot.open_viewer()


def test_drag_in_the_viewer_leads_the_arm_and_is_recorded(fake: FakeViewerModule) -> None:
    robot = SimRobot("A")
    view = robot.open_viewer(lead=True, sync_hz=1e9)  # sync every tick (fast, synchronous)
    (raw,) = fake.opened
    assert raw.kwargs == {"show_left_ui": False, "show_right_ui": False}
    assert view.n_syncs == raw.syncs == 1 and robot.viewer is view and robot.viewer_leads
    robot.start_lead_through()
    weld = robot.model.equality("hand_weld").id
    assert robot.data.eq_active[weld] == 0  # the drag, not the hand, leads
    with pytest.raises(RobotError, match="viewer leads"):
        robot.jog(0.0, 0.01, 0.0)
    tip0 = robot.site_position("peg_tip")
    robot.advance(0.5)  # nobody drags: the arm stays
    assert np.linalg.norm(robot.site_position("peg_tip") - tip0) < 1e-3
    raw.drag(_last_link(robot), np.array([0.0, 0.1, 0.0]))
    robot.advance(1.5)
    assert np.any(robot.data.xfrc_applied != 0.0)  # the viewer's perturbation force
    moved = robot.site_position("peg_tip") - tip0
    assert moved[1] > 0.03  # towards the mouse (+y), several cm
    raw.release()
    robot.advance(0.2)
    assert not np.any(robot.data.xfrc_applied)
    rec = robot.stop_lead_through()
    tips = robot.site_positions(rec.y)
    assert tips[-1, 1] - tips[0, 1] > 0.03  # the recording has the dragged motion
    assert view.n_syncs == raw.syncs >= rec.n_samples - 5  # once per control tick here
    view.close()
    view.close()
    assert raw.closed == 1 and robot.viewer is None and not view.is_running()


def test_watching_viewer_keeps_the_hand_weld_and_never_pushes_an_execution(
    fake: FakeViewerModule,
) -> None:
    robot = SimRobot("A")
    robot.open_viewer(lead=False, sync_hz=1e9)
    (raw,) = fake.opened
    robot.start_lead_through()
    assert robot.data.eq_active[robot.model.equality("hand_weld").id] == 1
    robot.jog(0.0, 0.01, 0.0)  # the keyboard still leads
    robot.advance(0.3)
    robot.stop_lead_through()
    # a drag while the robot executes is cleared after every sync: the arm tracks as always
    raw.drag(_last_link(robot), np.array([0.0, 0.2, 0.0]))
    q0 = robot.read_state().q
    from dmp_teach.dmp import Trajectory

    ref = Trajectory(np.array([0.0, 1.0]), np.vstack([q0, q0]), robot.joint_names)
    out = robot.execute(ref)
    assert np.max(np.abs(out.y - q0)) < 1e-3
    assert not np.any(robot.data.xfrc_applied)
    robot.close()  # closes the viewer too
    assert raw.closed == 1 and robot.viewer is None


def test_realtime_physics_thread_syncs_at_the_asked_rate_and_a_closed_window_detaches(
    fake: FakeViewerModule,
) -> None:
    robot = SimRobot("A", realtime_factor=1.0)
    view = robot.open_viewer(sync_hz=40.0)
    (raw,) = fake.opened
    robot.start_lead_through()
    time.sleep(0.5)
    n = raw.syncs
    assert 8 <= n <= 40 * 0.5 + 3  # ~40 Hz of wall clock (fewer on a busy machine)
    gaps = np.diff(raw.sync_times[1:])
    assert np.min(gaps) >= 1 / 40 - 2e-3
    raw.running = False  # the user closed the window
    time.sleep(0.1)
    assert robot.viewer is None and not view.is_running()
    weld = robot.model.equality("hand_weld").id
    assert robot.data.eq_active[weld] == 1  # the hand takes over again
    robot.stop_lead_through()
    robot.close()
    assert raw.syncs <= n + 5


def test_only_one_viewer_at_a_time(fake: FakeViewerModule) -> None:
    robot = SimRobot("B")
    view = robot.open_viewer()
    with pytest.raises(RobotError, match="open already"):
        robot.open_viewer()
    view.close()
    robot.open_viewer().close()
    assert len(fake.opened) == 2


def _last_link(robot: SimRobot) -> str:
    """The body carrying the tcp site (the link the person grabs)."""
    return str(robot.model.body(robot.model.site_bodyid[robot.model.site("tcp").id]).name)


def test_tui_opens_the_viewer_leading_or_watching_and_closes_it(
    fake: FakeViewerModule, tmp_path: Any
) -> None:
    from dmp_teach.cli.tui import build_app

    for lead, leads in (("viewer", True), ("operator", False)):
        app, close = build_app(db=tmp_path / f"{lead}.db", viewer=True, lead=lead, speed=50.0)
        raw = fake.opened[-1]
        robot = app.robot
        assert robot.viewer is not None and robot.viewer_leads is leads
        assert (app.operator is None) is leads
        assert "MuJoCo viewer" in app.sub_title if leads else "virtual operator" in app.sub_title
        close()
        assert raw.closed == 1 and robot.viewer is None
