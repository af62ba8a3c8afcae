"""Offscreen pictures of the cell: single frames, PNG files and storyboards.

Rendering uses ``mujoco.Renderer`` with an offscreen OpenGL context chosen by ``MUJOCO_GL``
(``egl`` with Mesa's EGL, or ``osmesa``; :mod:`dmp_teach.sim` sets ``egl`` when the variable
is unset and there is no display). Shadows and reflections are switched off (they dominate
software-rendering time). When no context can be created, :class:`RenderingUnavailable`
says what to install.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import OutputNotWritable, RenderingUnavailable
from dmp_teach.fsutil import atomic_output

if TYPE_CHECKING:
    from dmp_teach.sim.robot import SimRobot

Image = NDArray[np.uint8]

DEFAULT_SIZE = (640, 480)


def _offscreen_backend() -> None:
    """Use the backend named by ``MUJOCO_GL`` even if mujoco was imported before it was set.

    mujoco picks its GL context class when first imported; a process that imported mujoco
    before :mod:`dmp_teach.sim` set ``MUJOCO_GL=egl`` would otherwise try GLFW (a window).
    """
    want = os.environ.get("MUJOCO_GL", "").lower().strip()
    if want not in ("egl", "osmesa"):
        return
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # older layout: nothing to fix
        return
    if getattr(gl_context, "_MUJOCO_GL", want) == want:
        return
    os.environ.setdefault("PYOPENGL_PLATFORM", want)
    if want == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    gl_context.GLContext = GLContext
    gl_context._MUJOCO_GL = want


class Camera:
    """An offscreen renderer bound to one model (create once, render many frames).

    Parameters
    ----------
    model : mujoco.MjModel
    width, height : int
        Image size in pixels (at most the model's offscreen buffer, 1280 × 960).
    """

    def __init__(self, model: mujoco.MjModel, width: int = 640, height: int = 480) -> None:
        max_w, max_h = int(model.vis.global_.offwidth), int(model.vis.global_.offheight)
        if not (0 < width <= max_w and 0 < height <= max_h):
            raise RenderingUnavailable(
                f"image size {width}x{height} is outside 1x1 .. {max_w}x{max_h}; "
                "choose a smaller one"
            )
        try:
            _offscreen_backend()
            self.renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:  # any GL failure: say what to do
            backend = os.environ.get("MUJOCO_GL", "(unset)")
            raise RenderingUnavailable(
                f"offscreen rendering is not available (MUJOCO_GL={backend}: {exc}); install "
                "Mesa's EGL (apt-get install libegl1 libegl-mesa0) and set MUJOCO_GL=egl, or "
                "install libosmesa6 and set MUJOCO_GL=osmesa (./scripts/run does this)"
            ) from exc
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self.model = model
        self.option = mujoco.MjvOption()

    def render(
        self,
        data: mujoco.MjData,
        camera: str | int = "overview",
        paths: Sequence[tuple[NDArray[np.float64], Sequence[float]]] = (),
    ) -> Image:
        """RGB image, shape (height, width, 3), of ``data`` seen from ``camera``.

        ``paths`` are polylines drawn into the scene: ``(points (N, 3), rgba (4,))`` each,
        e.g. the peg-tip path of a trajectory (``SimRobot.site_positions``).
        """
        if isinstance(camera, str) and camera != "free":
            try:
                cam: str | int = self.model.camera(camera).id
            except KeyError as exc:
                names = [self.model.camera(i).name for i in range(self.model.ncam)]
                raise RenderingUnavailable(
                    f"no camera {camera!r} in this scene; use one of {', '.join(names)} or free"
                ) from exc
        else:
            cam = -1 if camera == "free" else camera
        self.renderer.update_scene(data, camera=cam, scene_option=self.option)
        for points, rgba in paths:
            _add_polyline(self.renderer.scene, np.asarray(points, dtype=float), rgba)
        return np.asarray(self.renderer.render(), dtype=np.uint8).copy()

    def close(self) -> None:
        """Release the GL context."""
        self.renderer.close()


def _add_polyline(
    scene: mujoco.MjvScene,
    points: NDArray[np.float64],
    rgba: Sequence[float],
    width: float = 0.0025,
) -> None:
    """Append ``points`` (N, 3) to ``scene`` as capsule segments (at most 400)."""
    if points.shape[0] < 2:
        return
    step = max(1, points.shape[0] // 400)
    pts = points[::step]
    if (points.shape[0] - 1) % step:
        pts = np.vstack([pts, points[-1:]])
    color = np.asarray(rgba, dtype=np.float32)
    eye = np.eye(3).ravel()
    zero = np.zeros(3)
    for a, b in itertools.pairwise(pts):
        if scene.ngeom >= scene.maxgeom:
            return
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, zero, zero, eye, color)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width, a, b)
        scene.ngeom += 1


def render_robot(
    robot: SimRobot, camera: str = "overview", size: tuple[int, int] = DEFAULT_SIZE
) -> Image:
    """A frame of ``robot``'s current state (shape (h, w, 3)); the renderer is cached."""
    cams: dict[tuple[int, int], Camera] = robot.__dict__.setdefault("_cameras", {})
    if size not in cams:
        cams[size] = Camera(robot.model, *size)
    with robot._lock:
        return cams[size].render(robot.data, camera)


def save_png(image: Image, path: str | Path) -> Path:
    """Write ``image`` (h, w, 3) as a PNG file; returns the path."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.image as mpimg

    path = _output_path(path)
    with atomic_output(path) as fh:  # temp file + fsync + rename; refuses symlinks
        mpimg.imsave(fh, image, format="png")
    return path


def _output_path(path: str | Path) -> Path:
    """``path`` as a ``.png`` file whose directory exists (created if needed)."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise OutputNotWritable(f"{path}: images are written as PNG; name the file *.png")
    if path.is_dir():
        raise OutputNotWritable(f"{path} is a directory; give a file name like cell.png")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputNotWritable(
            f"cannot create the directory {path.parent}: {exc.strerror or exc}"
        ) from None
    return path


def storyboard(
    panels: Sequence[tuple[str, Image]],
    path: str | Path,
    *,
    title: str | None = None,
    columns: int | None = None,
) -> Path:
    """Compose captioned frames side by side (like the paper's photo panels) into a PNG.

    Parameters
    ----------
    panels : sequence of (caption, image)
        Frames of shape (h, w, 3), e.g. start, failure, correction, success.
    path : path
        Output PNG.
    title : str, optional
        A line above the panels.
    columns : int, optional
        Panels per row (default: all in one row up to 4).
    """
    if not panels:
        raise ValueError("a storyboard needs at least one panel")
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = len(panels)
    cols = columns or min(n, 4)
    rows = (n + cols - 1) // cols
    h, w = panels[0][1].shape[:2]
    scale = 3.6 / w * 100
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(
            cols * w * scale / 100,
            rows * h * scale / 100 + 0.35 * rows + (0.4 if title else 0),
        ),
        dpi=150,
        squeeze=False,
    )
    letters = "abcdefghijklmnopqrstuvwxyz"
    for i, ax in enumerate(axes.ravel()):
        ax.axis("off")
        if i < n:
            caption, image = panels[i]
            ax.imshow(image)
            ax.set_title(f"({letters[i]}) {caption}", fontsize=8, loc="left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    try:
        path = _output_path(path)
        with atomic_output(path) as fh:  # temp file + fsync + rename; refuses symlinks
            fig.savefig(fh, format="png")
    finally:
        plt.close(fig)
    return path
