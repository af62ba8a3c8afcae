"""`dmp-teach sim ...`: pictures of the simulated cell, and the interactive MuJoCo viewer.

* ``dmp-teach sim render --scenario A|B -o FILE.png [--camera NAME] [--size WxH]``
  — the cell at the scenario's start pose (``--viewer``: open MuJoCo's viewer instead).
* ``dmp-teach sim storyboard --scenario A|B [--seed S] -o FILE.png [--camera NAME]``
  — runs one trial with the virtual operator (deficient demonstration → DMP → evaluation →
  correction → modified DMP → evaluation) and writes the four panels: start, failure,
  correction at the separation mark, result.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from dmp_teach.cli.common import check_output, nonneg_int
from dmp_teach.errors import DmpTeachError


def register(sub: argparse._SubParsersAction, root: argparse.ArgumentParser) -> None:
    """Add ``sim render`` and ``sim storyboard``."""
    sim = sub.add_parser("sim", help="the simulated cell: pictures and the viewer")
    sim_sub = sim.add_subparsers(dest="sim_command", metavar="SIM_COMMAND")
    sim.set_defaults(func=lambda args: (sim.print_help(), 2)[1])

    render = sim_sub.add_parser(
        "render", help="write a PNG of a scenario's cell (or open the viewer with --viewer)"
    )
    _common(render)
    render.add_argument("-o", "--output", metavar="FILE.png", help="output PNG file")
    render.add_argument(
        "--viewer",
        action="store_true",
        help="open MuJoCo's interactive viewer (needs a display); the arm is in lead-through: "
        "drag it with Ctrl + right mouse button",
    )
    render.set_defaults(func=_render)

    board = sim_sub.add_parser(
        "storyboard", help="run one trial with the virtual operator and write its picture panels"
    )
    _common(board)
    board.add_argument("-o", "--output", metavar="FILE.png", required=True, help="output PNG")
    board.add_argument(
        "--seed", type=nonneg_int, default=0, help="virtual operator seed (default 0)"
    )
    board.set_defaults(func=_storyboard)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", choices=("A", "B"), default="A", help="cell (default A)")
    p.add_argument(
        "--camera",
        default="overview",
        help="scene camera: overview (default), closeup, side, or free",
    )
    p.add_argument("--size", default="800x600", help="image size WxH in pixels (default 800x600)")


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as exc:
        raise DmpTeachError(f"--size must look like 800x600, got {text!r}") from exc
    return w, h


def _render(args: argparse.Namespace) -> int:
    from dmp_teach.sim import SimRobot
    from dmp_teach.sim.render import render_robot, save_png

    if not args.viewer:
        if not args.output:
            raise DmpTeachError("give an output file with -o FILE.png (or use --viewer)")
        check_output(args.output, suffixes=(".png",), what="image")
    size = _size(args.size)
    robot = SimRobot(args.scenario)
    if args.viewer:
        return _viewer(robot)
    path = save_png(render_robot(robot, args.camera, size), args.output)
    print(f"wrote {path}")
    return 0


def _viewer(robot: object) -> int:
    from dmp_teach.sim import SimRobot

    assert isinstance(robot, SimRobot)
    # SimRobot.open_viewer checks the display first (MuJoCo's viewer hangs or ends the process
    # when GLFW cannot open it) and syncs the viewer from the physics under the robot's lock.
    robot.start_lead_through()
    view = robot.open_viewer(lead=True)
    print("viewer open: Ctrl + right-drag a link to lead the arm; close the window to quit")
    try:
        while view.is_running():
            t0 = time.perf_counter()
            robot.advance(0.02)
            time.sleep(max(0.0, 0.02 - (time.perf_counter() - t0)))
    finally:
        view.close()
    rec = robot.stop_lead_through()
    print(f"recorded {rec.n_samples} samples ({rec.duration:.1f} s)")
    return 0


def _storyboard(args: argparse.Namespace) -> int:
    import mujoco

    from dmp_teach.sim.render import Camera, storyboard
    from dmp_teach.workflow.scripted import engine_trial

    check_output(args.output, suffixes=(".png",), what="storyboard image")
    w, h = _size(args.size)
    trial = engine_trial(args.scenario, args.seed)
    robot, deficient, corrective, final = (
        trial.robot,
        trial.deficient,
        trial.corrective,
        trial.final,
    )
    first, last, mark = trial.first, trial.last, trial.mark
    t_hit = first.details.get("first_collision_s")
    k_fail = deficient.nearest_sample(float(t_hit)) if isinstance(t_hit, float) else -1
    tips_d = robot.site_positions(deficient.y, "peg_tip")
    tips_c = robot.site_positions(corrective.y, "peg_tip")
    tips_f = robot.site_positions(final.y, "peg_tip")
    red, blue, green = (0.9, 0.1, 0.1, 1.0), (0.1, 0.35, 0.95, 1.0), (0.1, 0.75, 0.2, 1.0)
    frames = [
        ("the evaluation starts", deficient.y[0], []),
        (
            "deficient DMP: " + first.summary.split(";")[0],
            deficient.y[k_fail],
            [(tips_d[: len(tips_d) if k_fail < 0 else k_fail + 1], red)],
        ),
        (
            "correction: at the separation mark",
            corrective.y[mark],
            [(tips_d, red), (tips_c[: mark + 1], blue)],
        ),
        ("modified DMP: " + last.summary.split(";")[0], final.y[-1], [(tips_f, green)]),
    ]
    cam = Camera(robot.model, w, h)
    data = mujoco.MjData(robot.model)
    panels = []
    try:
        for caption, q, paths in frames:
            data.qpos[: len(q)] = np.asarray(q)
            mujoco.mj_forward(robot.model, data)
            panels.append((caption, cam.render(data, args.camera, paths)))
    finally:
        cam.close()
    title = f"Scenario {args.scenario}, seed {args.seed}"
    path = storyboard(panels, args.output, title=title, columns=4)
    print(f"{title}: initial {first.summary}; final {last.summary}")
    print(f"wrote {path}")
    return 0
