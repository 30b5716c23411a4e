"""The environments' ``render_mode="rgb_array"``: one frame per environment, drawn with Matplotlib's
Agg backend (imported here, on the first frame, never at ``import wmrdyn.envs``).

A frame shows the plane in the inertial frame I (x right, y up, equal scales, metres): the task's scene
(:meth:`~wmrdyn.envs.core.Task.scene`: the goal pose drawn as the robot's faint outline, a reference
path, tolerance rings, marked points) under the robot, drawn from its model's outline in B
(``model.footprint()``, a :class:`~wmrdyn.engine.protocol.Footprint`, placed by the pose; a heading
triangle for a model that has none), and the task's name and the episode's time.
"""

from __future__ import annotations

import math

import numpy as np

from ..engine.protocol import Footprint

__all__ = ["Renderer", "footprint"]

ROBOT, SOLID, GOAL, PATH, RING = "#1f4e9c", "#4a4a4a", "#2a9d3f", "#e07b00", "0.55"


def _heading_triangle(size: float = 0.15) -> Footprint:
    """The outline of a model without ``footprint()``: a triangle ``size`` [m] long along x_B."""
    return Footprint(outline=size * np.array([[0.6, 0.0], [-0.4, 0.35], [-0.4, -0.35]]))


def footprint(task, params: dict, state: dict, i: int) -> Footprint:
    """The outline in B of environment ``i``'s robot: its model built from its own parameter row (one robot,
    as ``footprint()`` asks), at its steering state where the task resumes one."""
    model = task.robot({k: float(v[i]) for k, v in params.items()})
    ask = getattr(model, "footprint", None)
    if ask is None:
        return _heading_triangle()
    joints = {"steering": np.asarray(state["steering"][i], dtype=float)} if "steering" in task.resumed else {}
    return ask(**joints)


def _to_world(points: np.ndarray, pose) -> np.ndarray:
    """r_I = (x, y) + R(psi) r_B: points (n, 2) [m] in B to I."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack([pose[0] + c * points[:, 0] - s * points[:, 1], pose[1] + s * points[:, 0] + c * points[:, 1]])


class Renderer:
    """One Matplotlib figure on the Agg canvas, drawn again for each frame.

    Parameters
    ----------
    size : (int, int)
        The frame's (width, height) [pixels], each from 64 to 4096.
    """

    def __init__(self, size=(400, 400)):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        try:
            width, height = (int(v) for v in size)
            ok = (width, height) == tuple(size) and 64 <= width <= 4096 and 64 <= height <= 4096
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"render_size: expected (width, height) in pixels, integers from 64 to 4096, got {size!r}")
        dpi = 100
        self.size = (width, height)
        self.figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        self.axes = self.figure.add_axes((0.1, 0.07, 0.87, 0.84))

    def _outline(self, fp: Footprint, pose, colour, alpha=1.0, dashed=False) -> None:
        ax = self.axes
        for solid in fp.solids:
            ax.fill(*_to_world(solid, pose).T, color=SOLID if not dashed else colour, alpha=alpha, lw=0)
        for line in (*fp.lines, *fp.marks):
            ax.plot(*_to_world(line, pose).T, color=colour, alpha=alpha, lw=1)
        ring = _to_world(np.vstack([fp.outline, fp.outline[:1]]), pose)
        ax.plot(*ring.T, color=colour, alpha=alpha, lw=1.5, ls="--" if dashed else "-")

    def frame(self, scene: dict, fp: Footprint, pose, title: str) -> np.ndarray:
        """The frame (height, width, 3) uint8 of the robot (outline ``fp`` in B) at ``pose`` (3,) [m, m,
        rad] in I, over ``scene`` (see :meth:`~wmrdyn.envs.core.Task.scene`)."""
        ax = self.axes
        ax.cla()
        if "path" in scene:
            ax.plot(*np.asarray(scene["path"]).T, color=PATH, lw=1.5)
        for centre, radius in scene.get("rings", ()):
            ax.add_patch(_circle(centre, radius))
        if "goal" in scene:
            self._outline(fp, np.asarray(scene["goal"], dtype=float), GOAL, alpha=0.6, dashed=True)
        points = np.asarray(scene.get("points", np.zeros((0, 2))), dtype=float).reshape(-1, 2)
        if len(points):
            ax.plot(points[:, 0], points[:, 1], "o", color=PATH, ms=3)
        self._outline(fp, pose, ROBOT)
        nose = max(float(np.max(fp.outline[:, 0])), 0.05)  # the heading: B to the outline's front along x_B
        ax.plot(*_to_world(np.array([[0.0, 0.0], [nose, 0.0]]), pose).T, color=ROBOT, lw=1.5)
        ax.plot(*_to_world(fp.centroid[None], pose).T, "o", color=ROBOT, ms=3, mfc="white")
        (x0, x1), (y0, y1) = scene["view"]
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.tick_params(labelsize=7)
        ax.set_title(title, fontsize=8, loc="left")
        self.canvas.draw()
        return np.array(np.asarray(self.canvas.buffer_rgba())[..., :3])  # a copy: the canvas is drawn again


def _circle(centre, radius):
    from matplotlib.patches import Circle

    return Circle(tuple(np.asarray(centre, dtype=float)), float(radius), fill=False, color=RING, lw=0.8, ls=":")
