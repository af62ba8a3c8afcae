"""Task checks on hand-placed states: insertion, collision (contacts by body), stuck."""

from __future__ import annotations

import mujoco
import numpy as np

from dmp_teach.sim import SimRobot, check_insertion, check_stuck, collision_contacts
from dmp_teach.sim.checks import ROLE_ALLOWED, ROLE_COLLISION, insertion_state


def place(robot: SimRobot, tip: np.ndarray) -> None:
    """Put the peg tip at ``tip`` (peg pointing down) and update contacts."""
    robot.data.qpos[:7] = robot.ik_tip(tip)
    robot.data.qvel[:] = 0
    mujoco.mj_forward(robot.model, robot.data)


def test_insertion_depth_lateral_and_hold() -> None:
    entry = np.array([0.3, -0.1, 0.07])
    # the realistic cell's check: >= 25 mm deep, <= 1 mm off the axis (0.5 mm clearance)
    inside = np.tile(entry + np.array([0.0005, 0.0, -0.027]), (60, 1))
    ok, depth, lateral = check_insertion(inside, entry)
    assert ok and abs(depth - 0.027) < 1e-12 and abs(lateral - 0.0005) < 1e-12
    shallow = np.tile(entry + np.array([0.0, 0.0, -0.010]), (60, 1))
    assert not check_insertion(shallow, entry)[0]
    off = np.tile(entry + np.array([0.0015, 0.0, -0.027]), (60, 1))
    assert not check_insertion(off, entry)[0]
    # inserted only for the last 20 ticks: not "held"
    brief = np.vstack([np.tile(entry + np.array([0, 0, 0.02]), (40, 1)), inside[:20]])
    assert not check_insertion(brief, entry)[0]
    d, r = insertion_state(entry + np.array([0.003, 0.004, -0.01]), entry)
    np.testing.assert_allclose([d[0], r[0]], [0.01, 0.005])


def test_peg_placed_in_the_hole_is_inserted_without_collision() -> None:
    robot = SimRobot("A")
    place(robot, robot.hole_entry + np.array([0.0, 0.0, -0.027]))
    tip = robot.site_position("peg_tip")
    assert check_insertion(np.tile(tip, (60, 1)), robot.hole_entry)[0]
    assert collision_contacts(robot.data, robot.roles) == []


def test_peg_against_the_hole_wall_is_an_allowed_contact() -> None:
    robot = SimRobot("A")
    # push the peg 0.3 mm into the +x wall of the hole (radius 10 mm, peg radius 9.5 mm)
    place(robot, robot.hole_entry + np.array([0.0008, 0.0, -0.02]))
    geoms = np.asarray(robot.data.contact.geom)[: robot.data.ncon]
    assert robot.data.ncon > 0
    world = [g for pair in geoms for g in pair if not robot.roles.arm[g]]
    assert all(robot.roles.role[g] == ROLE_ALLOWED for g in world)
    assert collision_contacts(robot.data, robot.roles) == []


def test_peg_on_the_case_top_next_to_the_hole_is_a_collision() -> None:
    robot = SimRobot("A")
    place(robot, robot.hole_entry + np.array([0.0, -0.04, -0.001]))  # 40 mm past, 1 mm into the top
    hits = collision_contacts(robot.data, robot.roles)
    assert ("peg_shaft", "case_A_top_ny") in hits


def test_obstacle_button_contact_in_b_and_removing_it() -> None:
    robot = SimRobot("B")
    mid = robot.case_positions()["mid"]
    # tip beside the obstacle head, 12 mm below its top: the peg touches it sideways
    place(robot, mid + np.array([0.0, -0.022, 0.028]))
    hits = {b for _, b in collision_contacts(robot.data, robot.roles)}
    assert "obstacle_mid_head" in hits
    robot.obstacle_present = False
    mujoco.mj_forward(robot.model, robot.data)
    assert not any(
        b.startswith("obstacle_mid") for _, b in collision_contacts(robot.data, robot.roles)
    )
    robot.obstacle_present = True
    assert robot.roles.role[robot.model.geom("obstacle_mid_head").id] == ROLE_COLLISION
    assert robot.model.geom_contype[robot.model.geom("obstacle_mid_head").id] == 1
    assert robot.model.geom_contype[robot.model.geom("obstacle_mid_head_vis").id] == 0


def test_holes_of_other_cases_are_not_allowed_in_b() -> None:
    robot = SimRobot("B")
    assert robot.roles.role[robot.model.geom("hole_left_wall_00").id] == ROLE_ALLOWED
    assert robot.roles.role[robot.model.geom("hole_mid_wall_00").id] == ROLE_COLLISION


def test_stuck_when_the_reference_runs_on_and_the_arm_stays() -> None:
    ref = np.column_stack([np.linspace(0, 0.2, 200), np.zeros(200), np.zeros(200)])
    follows = ref + 0.002
    assert check_stuck(ref, follows) == (False, -1, check_stuck(ref, follows)[2])
    blocked = ref.copy()
    blocked[80:, 0] = ref[80, 0]  # arm stops at tick 80, the reference goes on
    stuck, first, max_err = check_stuck(blocked, ref)
    assert stuck and 80 < first < 100 and abs(max_err - (0.2 - ref[80, 0])) < 1e-12
    brief = ref.copy()
    brief[80:110, 0] += 0.02  # a 30-tick excursion is not "stuck"
    assert not check_stuck(brief, ref)[0]


def test_execute_into_the_case_top_reports_collision_and_stuck() -> None:
    robot = SimRobot("A")
    from dmp_teach.dmp.trajectory import Trajectory

    q0 = robot.ik_tip(robot.hole_entry + np.array([0.0, -0.04, 0.03]))
    robot.reset(q0)
    q1 = robot.ik_tip(robot.hole_entry + np.array([0.0, -0.04, -0.03]))  # 30 mm into the case top
    t = np.arange(0, 1.5, 0.004)
    s = np.clip(t / 1.0, 0, 1)
    y = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    robot.execute(Trajectory(t, y, robot.joint_names))
    res = robot.task_result()
    assert res.collision and res.stuck and not res.success
    assert "case_A_top_ny" in res.details["collision_geoms"]
    tip = robot.site_position("peg_tip")
    assert tip[2] > robot.hole_entry[2] - 0.004  # the case stopped the peg
