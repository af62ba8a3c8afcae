"""Pilot test of the plot's orientation view (issue 23): a Cartesian DMP evaluated on the sim,
``t`` turns the tool-path view into the tool's orientation error against the DMP rollout.

The plotted angles are checked against an independent computation: scipy's rotations and
``Slerp`` of the same forward kinematics.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from dmp_teach.dmp import Trajectory, fit_cartesian
from dmp_teach.sim.robot import SimRobot
from dmp_teach.storage import Library
from dmp_teach.ui import make_app
from dmp_teach.workflow import TeachingSession
from tests.ui.conftest import FAST, press, settled, until

#: the demonstration's joint displacements (rad): the tool moves and turns
MOVE = np.array([0.2, -0.1, 0.0, 0.15, 0.0, 0.2, 0.3])


def _angles(kin: Any, traj: Trajectory, reference: Trajectory) -> np.ndarray:
    """Degrees between the tool orientations of ``traj`` and ``reference`` at ``traj``'s times
    from its start (the reference held after its end): scipy."""
    q = kin.poses(traj).y[:, 3:]
    r = kin.poses(reference).y[:, 3:]
    t_ref = reference.t - reference.t[0]
    t = np.clip(traj.t - traj.t[0], 0.0, t_ref[-1])
    slerp = Slerp(t_ref, Rotation.from_quat(r, scalar_first=True))
    rot = Rotation.from_quat(q, scalar_first=True)
    return np.asarray(np.degrees((rot * slerp(t).inv()).magnitude()))


async def orientation_view(
    pilot: Any, main: Any, session: Any
) -> tuple[dict[str, Any], Trajectory, Trajectory]:
    """From the tool-path view after an evaluation, ``t``: the orientation view's series by
    label, and the session's reference and evaluation it was drawn from."""
    assert main.plot_mode == "tool"
    await press(pilot, "t")
    assert main.plot_mode == "orientation"
    shown = main.shown
    assert shown is not None and shown.title.startswith("tool orientation error")
    reference, evaluation = session.reference, session.evaluation
    assert reference is not None and evaluation is not None
    return {x.label: x for x in shown.series}, reference, evaluation


async def test_the_orientation_view_of_a_cartesian_dmp(tmp_path: Path) -> None:
    robot = SimRobot("A", seed=5, realtime_factor=FAST)
    library = Library(tmp_path / "lib.db")
    try:
        kin = robot.pose_kinematics()
        q0 = robot.read_state().q
        t = np.linspace(0.0, 1.0, 251)
        s = (t / 1.0)[:, None]
        joints = q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * np.array(
            [0.2, -0.1, 0, 0.15, 0, 0.2, 0.3]
        )
        dmp = fit_cartesian(kin.poses(Trajectory(t, joints, robot.joint_names, "demonstration")))
        root = library.add_dmp(dmp, name="pose", origin="demonstration")
        session = TeachingSession(robot, library, scenario="A", formulation="cartesian")
        app = make_app(session, robot=robot, library=library)
        async with app.run_test(size=(120, 40)) as pilot:
            await settled(pilot, "idle")
            await press(pilot, "l")
            await until(pilot, lambda: getattr(app.screen, "shown_id", None) == root.id)
            await press(pilot, "enter")
            await settled(pilot, "ready")
            await press(pilot, "e")
            await settled(pilot, "awaiting_verdict", timeout=120)
            main = app.screen
            series, reference, evaluation = await orientation_view(pilot, main, session)
            assert np.max(series["DMP rollout"].y) < 1e-6  # the rollout against itself
            plotted = series["evaluation"].y
            assert np.allclose(plotted, _angles(kin, evaluation, reference), atol=1e-3)
            assert np.max(plotted) > 1e-4  # a measured motion, not a copy of the rollout
            await press(pilot, "t")
            assert main.plot_mode == "joint"
    finally:
        library.close()
        robot.close()
