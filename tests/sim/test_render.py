"""Offscreen rendering (must work here: EGL or OSMesa is part of the setup; no skipping)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import mujoco
import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.errors import RenderingUnavailable
from dmp_teach.sim import Camera, SimRobot, render_robot, save_png, storyboard


def test_render_a_small_image_of_each_scene(tmp_path: Path) -> None:
    for scenario in ("A", "B"):
        robot = SimRobot(scenario)
        img = render_robot(robot, "overview", (96, 72))
        assert img.shape == (72, 96, 3) and img.dtype == np.uint8
        assert img.std() > 10  # not a blank frame
        yellow = (img[..., 0] > 180) & (img[..., 1] > 140) & (img[..., 2] < 80)
        assert yellow.sum() > 10  # the yellow case(s) are in view
    save_png(img, tmp_path / "b.png")
    assert mpimg.imread(tmp_path / "b.png").shape[:2] == (72, 96)


def test_paths_are_drawn_and_unknown_cameras_refused() -> None:
    robot = SimRobot("A")
    cam = Camera(robot.model, 80, 60)
    try:
        plain = cam.render(robot.data, "closeup")
        line = np.array(
            [
                robot.hole_entry + np.array([0, -0.05, 0.02]),
                robot.hole_entry + np.array([0, 0.05, 0.02]),
            ]
        )
        drawn = cam.render(robot.data, "closeup", [(line, (0.0, 0.0, 1.0, 1.0))])
        assert np.abs(drawn.astype(int) - plain).sum() > 0
        with pytest.raises(RenderingUnavailable, match="overview"):
            cam.render(robot.data, "nope")
    finally:
        cam.close()
    with pytest.raises(RenderingUnavailable, match="size"):
        Camera(robot.model, 5000, 10)


def test_storyboard_writes_captioned_panels(tmp_path: Path) -> None:
    robot = SimRobot("B")
    frames = []
    data = mujoco.MjData(robot.model)
    cam = Camera(robot.model, 64, 48)
    for caption in ("start", "failure", "correction", "success"):
        frames.append((caption, cam.render(data, "overview")))
    cam.close()
    out = storyboard(frames, tmp_path / "story.png", title="test")
    img = mpimg.imread(out)
    assert img.shape[1] > 3 * img.shape[0]  # four panels in a row


def test_cli_sim_render(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cell.png"
    assert main(["sim", "render", "--scenario", "B", "-o", str(out), "--size", "64x48"]) == 0
    assert mpimg.imread(out).shape[:2] == (48, 64)
    assert main(["sim", "render", "--scenario", "A", "-o", str(out), "--camera", "x"]) == 2
    assert "no camera 'x'" in capsys.readouterr().err
    assert main(["sim", "render", "--scenario", "A", "--size", "big"]) == 2


def test_cli_sim_storyboard(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "board.png"
    assert (
        main(
            [
                "sim",
                "storyboard",
                "--scenario",
                "B",  # in the realistic cell A's correction fails on seed 2 (B's does not)
                "--seed",
                "2",
                "-o",
                str(out),
                "--size",
                "96x72",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "final inserted" in text and out.is_file()


def test_rendering_unavailable_is_one_clear_line(tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glfw"  # a windowing backend without a display cannot render
    proc = subprocess.run(
        [sys.executable, "-m", "dmp_teach", "sim", "render", "-o", str(tmp_path / "x.png")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "offscreen rendering is not available" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_viewer_without_a_display_is_refused_clearly(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["sim", "render", "--scenario", "A", "--viewer"]) == 2
    assert "needs a display" in capsys.readouterr().err


def test_image_writers_refuse_bad_paths_clearly(tmp_path: Path) -> None:
    from dmp_teach.errors import OutputNotWritable

    img = np.zeros((4, 6, 3), dtype=np.uint8)
    for bad, message in (
        (tmp_path / "x.jpgg", "PNG"),  # was PIL's KeyError
        (tmp_path / "x", "PNG"),  # was PIL's "unknown file extension"
    ):
        with pytest.raises(OutputNotWritable, match=message):
            save_png(img, bad)
        with pytest.raises(OutputNotWritable, match=message):
            storyboard([("a", img)], bad)
    (tmp_path / "d.png").mkdir()
    with pytest.raises(OutputNotWritable, match="is a directory"):
        save_png(img, tmp_path / "d.png")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["render", "-o", "{tmp}/cell"], "name it *.png"),
        (["render", "-o", "{tmp}"], "is a directory"),
        (["render", "-o", "{tmp}/no/cell.png"], "does not exist"),
        (["storyboard", "-o", "{tmp}/s.xyz"], "name it *.png"),  # was a traceback after a trial
        (["storyboard", "-o", "{tmp}/s.png", "--size", "64"], "--size must look like"),
    ],
)
def test_cli_sim_bad_outputs_fail_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    assert main(["sim", *(a.format(tmp=tmp_path) for a in argv)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_negative_operator_seed_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    from dmp_teach.errors import InvalidParameters
    from dmp_teach.sim import VirtualOperator

    with pytest.raises(InvalidParameters, match="seed"):
        VirtualOperator(SimRobot("A"), seed=-1)  # was numpy's ValueError
    with pytest.raises(SystemExit):
        main(["sim", "storyboard", "-o", "x.png", "--seed", "-1"])
    assert "expected a whole number >= 0" in capsys.readouterr().err


def test_cli_viewer_uses_the_robots_viewer_hook(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`sim render --viewer` goes through SimRobot.open_viewer: a display GLFW cannot open is
    one line (MuJoCo's own viewer hung or ended the process), and a window the user closes
    ends the command with the recording's length."""
    from dmp_teach.sim import viewer as viewer_mod

    from .test_viewer import FakeViewer, FakeViewerModule

    monkeypatch.setattr(viewer_mod, "display_problem", lambda: "GLFW cannot open ':57'")
    assert main(["sim", "render", "--viewer"]) == 2
    err = capsys.readouterr().err
    assert "needs a display (GLFW cannot open ':57')" in err and err.count("\n") == 1

    class ClosedByTheUser(FakeViewer):
        def sync(self) -> None:
            super().sync()
            self.running = self.syncs < 4

    module = FakeViewerModule()
    monkeypatch.setattr(module, "launch_passive", lambda m, d, **kw: ClosedByTheUser(m, d, **kw))
    monkeypatch.setattr(viewer_mod, "viewer_module", lambda: module)
    monkeypatch.setattr(viewer_mod, "display_problem", lambda: None)
    assert main(["sim", "render", "--viewer"]) == 0
    assert "recorded" in capsys.readouterr().out
