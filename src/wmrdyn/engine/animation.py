"""Animations of trajectories: the robots moving in the plane, written to GIF (Pillow) or MP4 (ffmpeg).

Each frame shows, in the inertial frame I (x right, y up, equal scales): every robot's footprint at
its pose (the chassis outline, the wheels at their steering and castor angles, the centroid C as a
small circle; asked of the model, ``model.footprint(...)``, see
:class:`~wmrdyn.engine.protocol.Footprint`), the body frame origin B as a 5 x 5 pixel square of pure
magenta (:data:`B_COLOUR`, used for nothing else), the path of B traced so far, the whole path faint
underneath, and a time stamp.

Frame timing. With ``fps`` frames per second [1/s] and the real-time factor ``speed`` (simulated
seconds per second of the animation), frame k shows the state at

    t_k = t_0 + k h,   h = speed / fps,   k = 0, 1, ..., floor((t_end - t_0) / h)

(t_0 the first sample, 0 for :func:`~wmrdyn.engine.simulate.simulate`'s runs, t_end the last). Where
t_end is not on that grid (further than 10^-6 h from it), one more frame shows the final state at
t_end: the last partial interval is shown as a full frame period, so the animation always ends on the
final state and runs at most one frame period longer than (t_end - t_0) / speed. Between samples the
pose (heading unwrapped, as recorded) and the recorded steering and castor angles are interpolated
linearly. A GIF stores each frame's delay in hundredths of a second: frame k is shown
round(100 (k + 1) / fps) - round(100 k / fps) hundredths, which is 1000 / fps ms for every frame
where 100 / fps is a whole number (fps = 1, 2, 4, 5, 10, 20, 25, 50) and keeps the average exact
otherwise; a GIF plays at most :data:`GIF_MAX_FPS` frames per second.

The axes limits are fixed for the whole animation (the whole path and every footprint, with a
margin, at equal scales), so one affine map, :class:`View`, takes (x, y) [m] in I to pixels in every
frame; a GIF carries it in its comment (:meth:`View.from_comment` reads it back). The static parts
(axes, grid, labels, the faint path) are drawn once with Matplotlib; the moving parts are drawn on
each frame with Pillow in the GIF's own palette, so no frame is quantized and the magenta of B
survives exactly. Frames are written one by one: memory does not grow with their number.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import _validate as check
from .._files import atomic_path

__all__ = ["FrameClock", "View", "Animation", "animate", "animation_view", "check_output",
           "MAX_FRAMES", "MIN_FPS", "MAX_FPS", "GIF_MAX_FPS", "B_COLOUR", "FORMATS"]  # fmt: skip

MAX_FRAMES = 10_000
"""The most frames an animation may have (e.g. 500 s at 20 frames/s)."""
MIN_FPS = 0.01
"""The lowest frame rate [1/s]: a frame every 100 s (a GIF holds a frame at most 655 s, its delays in 1/100 s in 16 bits)."""
MAX_FPS = 1000.0
"""The highest frame rate [1/s] of any animation (an MP4's; a GIF's is :data:`GIF_MAX_FPS`)."""
GIF_MAX_FPS = 50.0
"""The highest frame rate of a GIF [1/s]: its delays are in 1/100 s, and viewers slow delays under 0.02 s."""
B_COLOUR = (255, 0, 255)
"""The RGB colour of B's marker, pure magenta; nothing else in a frame has it."""
FORMATS = (".gif", ".mp4")
"""The file types :func:`animate` writes (MP4 needs ``ffmpeg`` on the PATH)."""

_ON_GRID = 1e-6  # t_end within this fraction of a frame period of the grid: no extra frame
_MARGINS = (64, 34, 16, 46)  # left, top, right, bottom [px]: room for the tick labels and the time stamp
_N_BACKGROUND = 200  # palette entries for the static background; the drawing colours follow
_MARKER, _CHASSIS, _SOLID, _MARK, _TEXT, _TRACE = range(_N_BACKGROUND, _N_BACKGROUND + 6)
_TRACE_COLOURS = ((31, 119, 180), (214, 39, 40), (44, 160, 44), (255, 127, 14), (148, 103, 189),
                  (140, 86, 75), (23, 190, 207), (188, 189, 34))  # fmt: skip
_PALETTE = (B_COLOUR, (40, 40, 40), (105, 105, 105), (250, 250, 250), (0, 0, 0)) + _TRACE_COLOURS
_JOINTS = (("steering", "steering"), ("castor", "castor_angles"))  # footprint keyword, trajectory extra
_COMMENT = "wmrdyn view"


def _up(x: float) -> str:
    """x to 3 significant digits, rounded up."""
    e = math.floor(math.log10(x)) - 2
    return f"{math.ceil(x / 10**e) * 10**e:.3g}"


def _down(x: float) -> str:
    """x to 3 significant digits, rounded down."""
    e = math.floor(math.log10(x)) - 2
    return f"{math.floor(x / 10**e) * 10**e:.3g}"


@dataclass(frozen=True)
class FrameClock:
    """When the frames of an animation are: ``fps`` frames per second at ``speed`` times real time.

    Parameters
    ----------
    fps : float
        Frames per second of the animation [1/s], from :data:`MIN_FPS` (0.01) to :data:`MAX_FPS` (1000).
    speed : float
        Real-time factor: simulated seconds per second of the animation [s/s], finite and > 0.
    """

    fps: float = 20.0
    speed: float = 1.0

    def __post_init__(self):
        for name in ("fps", "speed"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"{name}: expected a number > 0, got {check._show(value)}") from None
            if not 0 < value < math.inf:
                raise ValueError(f"{name}: expected a finite number > 0, got {check._show(getattr(self, name))}")
            if name == "fps" and not MIN_FPS <= value <= MAX_FPS:
                raise ValueError(f"fps: expected a frame rate from {MIN_FPS:g} to {MAX_FPS:g} frames/s (at most {GIF_MAX_FPS:g} "
                                 f"for a GIF), got {check._show(getattr(self, name))}")  # fmt: skip
            object.__setattr__(self, name, value)

    @property
    def step(self) -> float:
        """h = speed / fps [s]: the simulated time from one frame to the next."""
        return self.speed / self.fps

    def count(self, t0: float, t_end: float) -> int:
        """The number of frames from ``t0`` to ``t_end`` [s] (see the module's timing rule); at most
        ``MAX_FRAMES + 1`` where there would be more.

        Parameters
        ----------
        t0, t_end : float
            The first and last sample times [s], t_end >= t0.
        """
        span = float(t_end) - float(t0)
        steps = span / self.step if self.step > 0 else math.inf
        if not math.isfinite(steps) or steps > MAX_FRAMES:
            return MAX_FRAMES + 1
        m = math.floor(steps + _ON_GRID)
        return m + 1 + (1 if steps - m > _ON_GRID else 0)

    def check(self, t0: float, t_end: float) -> int:
        """:meth:`count`, refusing more than :data:`MAX_FRAMES` frames with a message naming fps and speed.

        Parameters
        ----------
        t0, t_end : float
            The first and last sample times [s].
        """
        n = self.count(t0, t_end)
        if n > MAX_FRAMES:
            span = float(t_end) - float(t0)
            most = MAX_FRAMES - 2  # steps: with t_0 and a final frame off the grid, MAX_FRAMES frames
            raise ValueError(
                f"fps, speed: {span:g} s at {self.fps:g} frames/s and speed {self.speed:g} makes more than {MAX_FRAMES} "
                f"frames, the limit; use speed >= {_up(span * self.fps / most)} or fps <= {_down(most * self.speed / span)}"
            )
        return n

    def times(self, t0: float, t_end: float) -> np.ndarray:
        """The frame times t_k [s], shape (n,): t0 + k h, and t_end where it is off the grid.

        Parameters
        ----------
        t0, t_end : float
            The first and last sample times [s].
        """
        n = self.check(t0, t_end)
        span = float(t_end) - float(t0)
        m = math.floor(span / self.step + _ON_GRID)
        t = float(t0) + self.step * np.arange(m + 1)
        if n > m + 1:
            t = np.append(t, float(t_end))
        return np.minimum(t, float(t_end))

    def gif_delays(self, n: int) -> list[int]:
        """Each frame's delay in a GIF [ms], whole hundredths of a second:
        10 (round(100 (k + 1) / fps) - round(100 k / fps)).

        Parameters
        ----------
        n : int
            The number of frames.
        """
        ends = np.round(100.0 * np.arange(n + 1) / self.fps).astype(np.int64)
        return [int(10 * d) for d in np.diff(ends)]


@dataclass(frozen=True)
class View:
    """The map from the inertial plane to a frame's pixels, the same in every frame.

    Attributes
    ----------
    xlim, ylim : tuple of float
        The axes limits (min, max) [m] in I; equal scales along x and y.
    size : tuple of int
        The frame's (width, height) [px].
    box : tuple of int
        The axes' (left, top, width, height) [px] in the frame.
    """

    xlim: tuple
    ylim: tuple
    size: tuple
    box: tuple

    @property
    def scale(self) -> float:
        """Pixels per metre, along x and y alike [px/m]."""
        return self.box[2] / (self.xlim[1] - self.xlim[0])

    def to_pixels(self, xy) -> np.ndarray:
        """Pixel coordinates (column, row) of points (x [m], y [m]) in I, shape (..., 2).

        Integer values are pixel centres, (0, 0) the top-left pixel of the frame, as Pillow counts
        them (``image.getpixel((column, row))``).

        Parameters
        ----------
        xy : array_like, shape (..., 2)
            Points (x, y) [m] in I.
        """
        xy = np.asarray(xy, dtype=float)
        left, top = self.box[0], self.box[1]
        s = self.scale
        column = left + (xy[..., 0] - self.xlim[0]) * s - 0.5
        row = top + (self.ylim[1] - xy[..., 1]) * s - 0.5
        return np.stack([column, row], axis=-1)

    def comment(self) -> str:
        """The view as text, for a GIF's comment: ``wmrdyn view xlim=a,b ylim=c,d size=w,h box=l,t,w,h``."""

        def join(values):
            return ",".join(repr(float(v)) if isinstance(v, float) else str(v) for v in values)

        return f"{_COMMENT} xlim={join(self.xlim)} ylim={join(self.ylim)} size={join(self.size)} box={join(self.box)}"

    @classmethod
    def from_comment(cls, text) -> "View":
        """The view a GIF written by :func:`animate` carries in its comment (``Image.open(path).info["comment"]``).

        Parameters
        ----------
        text : str or bytes
            The comment, as :meth:`comment` wrote it.
        """
        if isinstance(text, bytes):
            text = text.decode("ascii", "replace")
        if not text.startswith(_COMMENT + " "):
            raise ValueError(f"text: expected a comment starting with {_COMMENT!r}, got {text[:40]!r}")
        fields = dict(item.split("=", 1) for item in text[len(_COMMENT) + 1 :].split())
        return cls(
            xlim=tuple(float(v) for v in fields["xlim"].split(",")),
            ylim=tuple(float(v) for v in fields["ylim"].split(",")),
            size=tuple(int(v) for v in fields["size"].split(",")),
            box=tuple(int(v) for v in fields["box"].split(",")),
        )


@dataclass(frozen=True, eq=False)
class Animation:
    """What :func:`animate` wrote.

    Attributes
    ----------
    path : Path
        The file.
    times : ndarray, shape (n,)
        The frame times t_k [s].
    view : View
        The map from I to the frames' pixels.
    seconds : float
        The wall time the rendering and writing took [s].
    """

    path: Path
    times: np.ndarray
    view: View
    seconds: float

    @property
    def n_frames(self) -> int:
        """The number of frames."""
        return len(self.times)


# -- what to draw ------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Robot:
    """One robot's samples and model: t (K,), pose (K, 3), joints {keyword: (K,) or (K, k)}."""

    t: np.ndarray
    pose: np.ndarray
    joints: dict
    model: object


def _robots(traj, model) -> list[_Robot]:
    """The robots of a Trajectory (pose (K, 3)) or a BatchTrajectory (pose (N, K, 3)), each with its model."""
    pose = np.asarray(traj.pose, dtype=float)
    t = np.asarray(traj.t, dtype=float)
    if len(t) == 0:
        raise ValueError("traj: no samples to animate")
    batch = pose.ndim == 3
    n = pose.shape[0] if batch else 1
    if n == 0:
        raise ValueError("traj: no robots to animate")
    models = list(model) if isinstance(model, (list, tuple)) else [model] * n
    if len(models) != n:
        raise ValueError(f"model: expected one model or one per robot ({n}), got {len(models)}")
    out = []
    for i, m in enumerate(models):
        extra = {kw: np.asarray(traj.extra[key][i] if batch else traj.extra[key], dtype=float)
                 for kw, key in _JOINTS if key in traj.extra}  # fmt: skip
        out.append(_Robot(t=t, pose=pose[i] if batch else pose, joints=extra, model=m))
    return out


def _interp(t_frames, t, values) -> np.ndarray:
    """values (K,) or (K, k) at t_frames, linear between samples."""
    values = np.asarray(values, dtype=float)
    if len(t) == 1:
        return np.repeat(values[:1], len(t_frames), axis=0)
    if values.ndim == 1:
        return np.interp(t_frames, t, values)
    return np.column_stack([np.interp(t_frames, t, values[:, j]) for j in range(values.shape[1])]).reshape(len(t_frames), -1)


def _heading_triangle(size: float):
    """A footprint for a model that has none: a triangle of length ``size`` [m] pointing along x_B."""
    from .protocol import Footprint

    tri = size * np.array([[0.6, 0.0], [-0.4, 0.35], [-0.4, -0.35]])
    return Footprint(outline=tri, centroid=np.zeros(2))


def _shapes(robot: _Robot, t_frames: np.ndarray, fallback: float) -> list:
    """The robot's footprint (in B) at each frame: asked of the model, once where nothing moves in it."""
    ask = getattr(robot.model, "footprint", None)
    if ask is None:
        return [_heading_triangle(fallback)] * len(t_frames)
    if not robot.joints:
        return [ask()] * len(t_frames)
    joints = {kw: _interp(t_frames, robot.t, v) for kw, v in robot.joints.items()}
    return [ask(**{kw: v[k] for kw, v in joints.items()}) for k in range(len(t_frames))]


def _to_world(points: np.ndarray, pose) -> np.ndarray:
    """r_I = (x, y) + R(psi) r_B: points (n, 2) [m] in B to I."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack([pose[0] + c * points[:, 0] - s * points[:, 1], pose[1] + s * points[:, 0] + c * points[:, 1]])


def _fit_view(points: np.ndarray, size) -> View:
    """Limits around ``points`` (n, 2) [m] with a 5 % margin, at equal scales, filling the axes box."""
    width, height = size
    left, top, right, bottom = _MARGINS
    box = (left, top, width - left - right, height - top - bottom)
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    pad = 0.05 * max(span) + 1e-6
    lo, hi, span = lo - pad, hi + pad, span + 2 * pad
    scale = min(box[2] / span[0], box[3] / span[1])
    centre = 0.5 * (lo + hi)
    half = 0.5 * np.array([box[2], box[3]]) / scale
    return View(xlim=(float(centre[0] - half[0]), float(centre[0] + half[0])),
                ylim=(float(centre[1] - half[1]), float(centre[1] + half[1])), size=(int(width), int(height)), box=box)  # fmt: skip


def _check_size(size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size)
        ok = (w, h) == tuple(size) and 240 <= w <= 4096 and 200 <= h <= 4096 and w % 2 == 0 and h % 2 == 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"size: expected (width, height) in pixels, even integers from 240 x 200 to 4096 x 4096, got {check._show(size)}")
    return w, h


@dataclass(frozen=True, eq=False)
class _Plan:
    times: np.ndarray
    poses: list  # per robot: (n, 3) at the frame times
    shapes: list  # per robot: n footprints in B
    view: View


def _plan(robots, clock: FrameClock, size) -> _Plan:
    t0, t_end = float(robots[0].t[0]), float(robots[0].t[-1])
    times = clock.times(t0, t_end)
    path = np.concatenate([r.pose[:, :2] for r in robots])
    fallback = 0.05 * max(float(np.ptp(path[:, 0])), float(np.ptp(path[:, 1])), 1.0)
    poses, shapes, points = [], [], [path]
    for r in robots:
        pose = _interp(times, r.t, r.pose)
        drawn = _shapes(r, times, fallback)
        if all(f is drawn[0] for f in drawn):  # the same shape throughout: bound it by its radius
            ring = drawn[0].radius * np.array([[1, 1], [-1, -1]])
            points.append(np.concatenate([pose[:, :2] + ring[0], pose[:, :2] + ring[1]]))
        else:
            points.extend(_to_world(np.concatenate(_parts(f)), p) for f, p in zip(drawn, pose))
        poses.append(pose)
        shapes.append(drawn)
    return _Plan(times=times, poses=poses, shapes=shapes, view=_fit_view(np.concatenate(points), size))


def _parts(fp) -> list:
    return [fp.outline, *fp.solids, *fp.lines, *fp.marks, fp.centroid[None]]


# -- drawing -----------------------------------------------------------------------------------------


def _background(robots, view: View, title: str):
    """The static frame (axes, grid, labels, each whole path faint) as a P image with the full palette."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    width, height = view.size
    left, top, w, h = view.box
    dpi = 100
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((left / width, (height - top - h) / height, w / width, h / height))
    for i, r in enumerate(robots):
        colour = np.array(_TRACE_COLOURS[i % len(_TRACE_COLOURS)]) / 255
        ax.plot(r.pose[:, 0], r.pose[:, 1], color=0.25 * colour + 0.75, lw=1.0)
    ax.set_xlim(*view.xlim)
    ax.set_ylim(*view.ylim)
    ax.set_aspect("auto")  # the limits already have equal scales for this box
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.4, alpha=0.5)
    if title:
        fig.text(1 - 16 / width, 1 - 8 / height, title, ha="right", va="top", fontsize=9, color="0.3")
    canvas.draw()
    rgb = np.asarray(canvas.buffer_rgba())[..., :3]
    if rgb.shape[:2] != (height, width):  # Matplotlib rounds the figure size to whole pixels
        rgb = np.asarray(Image.fromarray(rgb).resize((width, height)))
    image = Image.fromarray(np.ascontiguousarray(rgb)).quantize(colors=_N_BACKGROUND, method=Image.Quantize.MEDIANCUT,
                                                                 dither=Image.Dither.NONE)  # fmt: skip
    palette = (image.getpalette() or [])[: 3 * _N_BACKGROUND]
    palette += [0] * (3 * _N_BACKGROUND - len(palette))
    for j in range(_N_BACKGROUND):  # keep B's colour for B alone
        if tuple(palette[3 * j : 3 * j + 3]) == B_COLOUR:
            palette[3 * j + 1] = 1
    palette += [c for colour in _PALETTE for c in colour]
    palette += [0] * (768 - len(palette))
    image.putpalette(palette)
    return image


def _font():
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=14)
    except (TypeError, OSError, ImportError):  # Pillow < 10.1, or no FreeType: the bitmap font
        return ImageFont.load_default()


def _stamp_format(times: np.ndarray) -> str:
    """A format that tells every two consecutive frame times apart (so that no two frames are alike)."""
    gaps = np.diff(times)
    smallest = float(np.min(gaps)) if len(gaps) else 1.0
    digits = min(max(1, math.ceil(-math.log10(smallest) - 1e-9)), 12)
    while digits < 12 and len({f"{t:.{digits}f}" for t in times}) < len(times):
        digits += 1
    return f"t = {{:.{digits}f}} s"


def _frames(robots, plan: _Plan, title: str, progress=None):
    """Yield each frame as a P image (the background's palette)."""
    from PIL import ImageDraw

    view, times = plan.view, plan.times
    canvas = _background(robots, view, title)
    trace = ImageDraw.Draw(canvas)
    font = _font()
    stamp = _stamp_format(times)
    where = [view.to_pixels(r.pose[:, :2]) for r in robots]  # every sample, in pixels
    at = [view.to_pixels(p[:, :2]) for p in plan.poses]  # B at the frame times
    last = [0] * len(robots)
    for k, t in enumerate(times):
        for i, r in enumerate(robots):
            upto = int(np.searchsorted(r.t, t, side="right"))
            points = np.concatenate([at[i][max(k - 1, 0)][None], where[i][last[i] : upto], at[i][k][None]])
            last[i] = upto
            trace.line([tuple(p) for p in points], fill=_TRACE + i % len(_TRACE_COLOURS), width=2)
        frame = canvas.copy()
        draw = ImageDraw.Draw(frame)
        for i in range(len(robots)):
            _draw_robot(draw, plan.shapes[i][k], plan.poses[i][k], view)
        for i in range(len(robots)):  # B on top of every robot
            c, r_ = (int(round(v)) for v in at[i][k])
            draw.rectangle((c - 2, r_ - 2, c + 2, r_ + 2), fill=_MARKER)
        draw.text((view.box[0], 9), stamp.format(t), fill=_TEXT, font=font)
        if progress is not None:
            progress.update(k + 1)
        yield frame


def _draw_robot(draw, fp, pose, view: View) -> None:
    def px(points):
        return [tuple(p) for p in view.to_pixels(_to_world(points, pose))]

    for solid in fp.solids:
        draw.polygon(px(solid), fill=_SOLID, outline=_CHASSIS)
    for line in fp.lines:
        draw.line(px(line), fill=_CHASSIS, width=2)
    for mark in fp.marks:
        draw.line(px(mark), fill=_MARK, width=1)
    draw.polygon(px(fp.outline), outline=_CHASSIS, width=2)
    ((c, r),) = view.to_pixels(_to_world(fp.centroid[None], pose))
    draw.ellipse((c - 3, r - 3, c + 3, r + 3), outline=_CHASSIS, width=1)


# -- files -------------------------------------------------------------------------------------------


def check_output(path, fps: float) -> str:
    """The format ``path`` asks for (``".gif"`` or ``".mp4"``), refusing what cannot be written.

    Parameters
    ----------
    path : str or Path
        The file to write: ``.gif``, or ``.mp4`` where ``ffmpeg`` is on the PATH.
    fps : float
        Frames per second [1/s]: at most :data:`GIF_MAX_FPS` for a GIF.

    Raises
    ------
    ValueError
        ``"path: ..."`` for another extension, or ``.mp4`` without ffmpeg; ``"fps: ..."`` for a GIF
        faster than 50 frames/s.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"path: expected a file ending in .gif or .mp4, got {str(path)[:200]!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError(
            f"path: writing {Path(path).name} (MP4) needs ffmpeg on the PATH, and there is none; install ffmpeg, or write a .gif"
        )
    if suffix == ".gif" and float(fps) > GIF_MAX_FPS:
        raise ValueError(f"fps: a GIF plays at most {GIF_MAX_FPS:g} frames/s (its delays are in 1/100 s), got {float(fps):g}; "
                         "use fps <= 50, or write an .mp4")  # fmt: skip
    return suffix


def _write_gif(path: Path, frames, delays, view: View) -> None:
    """Frames (P images of one palette) to a GIF, one at a time: each frame is stored as the box that
    changed since the previous one (disposal: keep), with its delay; the view goes in the comment."""
    from PIL import GifImagePlugin

    previous = None
    with open(path, "wb") as fp:
        for k, frame in enumerate(frames):
            pixels = np.asarray(frame)
            if previous is None:
                header, _ = GifImagePlugin.getheader(frame, None, {"loop": 0, "comment": view.comment(), "duration": delays[0]})
                fp.write(b"".join(header))
                box = (0, 0, frame.width, frame.height)
            else:
                rows, cols = np.nonzero(np.any(pixels != previous, axis=1))[0], np.nonzero(np.any(pixels != previous, axis=0))[0]
                box = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1) if len(rows) else (0, 0, 1, 1)
            previous = pixels
            for chunk in GifImagePlugin.getdata(frame.crop(box), offset=box[:2], duration=delays[k], disposal=1):
                fp.write(chunk)
        fp.write(b";")


def _write_mp4(path: Path, frames, fps: float, size) -> None:
    """Frames piped to ffmpeg as raw RGB, encoded H.264 (yuv420p)."""
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise OSError(f"{path.name}: ffmpeg is needed to write an MP4 and is not on the PATH")
    command = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{size[0]}x{size[1]}",
               "-r", repr(float(fps)), "-i", "-", "-an", "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-f", "mp4", str(path)]  # fmt: skip
    proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        for frame in frames:
            proc.stdin.write(frame.convert("RGB").tobytes())
        proc.stdin.close()
        error = proc.stderr.read().decode("utf-8", "replace")
        if proc.wait() != 0:
            raise OSError(f"ffmpeg failed (exit status {proc.returncode}): {' '.join(error.split())[:300]}")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def animation_view(traj, model=None, *, fps: float = 20.0, speed: float = 1.0, size=(640, 480)) -> View:
    """The :class:`View` that :func:`animate` uses for these arguments (without drawing anything).

    Parameters
    ----------
    traj : Trajectory or BatchTrajectory
        The samples.
    model : model or sequence of models, optional
        As for :func:`animate`.
    fps : float
        Frames per second [1/s].
    speed : float
        Real-time factor [s/s].
    size : tuple of int
        (width, height) [px].
    """
    return _plan(_robots(traj, model), FrameClock(fps, speed), _check_size(size)).view


def animate(traj, path, *, model=None, fps: float = 20.0, speed: float = 1.0, size=(640, 480), title: str = "",
            progress: bool | None = False) -> Animation:  # fmt: skip
    """Write an animation of ``traj``: the robots moving in I, their paths, a time stamp (GIF or MP4).

    Frame k shows the state at t_k = t_0 + k speed / fps, with one more frame at the final time where
    it falls between two (see the module's timing rule); a GIF shows each frame 1000 / fps ms (in
    whole hundredths of a second). The file appears whole or not at all.

    Parameters
    ----------
    traj : Trajectory or BatchTrajectory
        The samples: pose (x [m], y [m], psi [rad]) of B in I, and where recorded the ``steering``
        states and ``castor_angles`` [rad], which the wheels are drawn at. A batch draws every robot in
        one view, each path in a colour of its own.
    path : str or Path
        The file: ``.gif``, or ``.mp4`` (needs ``ffmpeg`` on the PATH).
    model : model or sequence of models, optional
        The simulated model (a trajectory does not record it): its ``footprint(...)`` gives the
        outline and the wheels (:class:`~wmrdyn.engine.protocol.Footprint`). For a batch, one model
        drawn for every robot or one per robot. A model without ``footprint``, or None, is drawn as
        a heading triangle 5 % of the path's size.
    fps : float
        Frames per second of the animation [1/s], > 0 (at most 50 for a GIF).
    speed : float
        Real-time factor: simulated seconds per second of the animation [s/s], > 0.
    size : tuple of int
        The frames' (width, height) [px], even.
    title : str
        Text at the top right of every frame (default none).
    progress : bool or None
        Show a progress bar on stderr for a render of more than 2 s (None: only on a terminal).

    Returns
    -------
    Animation
        The path, the frame times, the view (world to pixels) and the time taken.

    Raises
    ------
    ValueError
        For bad arguments, naming the argument (more than :data:`MAX_FRAMES` frames among them),
        before anything is drawn.
    """
    from ._progress import Progress

    start = time.perf_counter()
    clock = FrameClock(fps, speed)
    path = Path(path)
    suffix = check_output(path, clock.fps)
    size = _check_size(size)
    robots = _robots(traj, model)
    plan = _plan(robots, clock, size)
    bar = Progress(len(plan.times), progress, label="rendering")
    frames = _frames(robots, plan, str(title), bar)
    try:
        with atomic_path(path) as tmp:
            if suffix == ".gif":
                _write_gif(tmp, frames, clock.gif_delays(len(plan.times)), plan.view)
            else:
                _write_mp4(tmp, frames, clock.fps, size)
    finally:
        frames.close()
        bar.close()
    return Animation(path=path, times=plan.times, view=plan.view, seconds=time.perf_counter() - start)
