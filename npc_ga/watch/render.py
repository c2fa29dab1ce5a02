"""Headless software renderer of a Trajectory: animated GIF, MP4, PNG strip of key frames.

No OpenGL and no display: every box of every body is projected with a
perspective camera that follows the pelvis, its faces are back-face culled,
sorted far to near (painter's algorithm) and filled with Lambert shading; a
ground plane with a 0.5 m grid and soft box shadows goes underneath. Pillow
draws; Pillow writes GIF and PNG, imageio-ffmpeg writes MP4.

World axes as in the simulator: x forward (the walk), y left, z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from npc_ga.errors import ConfigError

SKY_TOP, SKY_BOTTOM = (150, 180, 215), (225, 235, 245)
GROUND = (196, 190, 172)
GRID = (160, 153, 135)
GRID_MAJOR = (120, 112, 95)
SHADOW = (150, 144, 128)
TEXT = (30, 30, 30)
# body colours by name: trunk blue, left limbs orange, right limbs green
_COLOURS = {"pelvis": (70, 110, 180), "torso": (80, 125, 200)}
_LEFT, _RIGHT = (225, 130, 55), (70, 165, 95)
LIGHT = np.array([0.4, -0.5, 0.77]) / np.linalg.norm([0.4, -0.5, 0.77])  # towards the light
# the 6 faces of a box, as corner indices (corner k has signs of bits 0, 1, 2 for x, y, z), outward
_FACES = ((0, 2, 6, 4), (1, 5, 7, 3), (0, 4, 5, 1), (2, 3, 7, 6), (0, 1, 3, 2), (4, 6, 7, 5))
_SIGNS = np.array([[1 if k & 1 else -1, 1 if k & 2 else -1, 1 if k & 4 else -1] for k in range(8)], float)
_NORMALS = np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]], float)


@dataclass(frozen=True)
class Camera:
    """A perspective camera that follows the pelvis.

    Attributes:
        width, height: image size in pixels.
        fov_deg: vertical field of view.
        offset: eye position relative to the followed point (m): default in
            front of the NPC and to its right, a little above the hips.
        target_height: height (m) of the point looked at, above the ground.
        smoothing: 0 follows the pelvis rigidly; up to 1 lags behind it
            (an exponential average per frame) for a steadier picture.
    """

    width: int = 640
    height: int = 480
    fov_deg: float = 40.0
    offset: tuple = (1.6, -3.4, 0.45)
    target_height: float = 0.85
    smoothing: float = 0.8

    def __post_init__(self):
        for name in ("width", "height"):
            value = getattr(self, name)
            if not isinstance(value, int) or not 16 <= value <= 4096:
                raise ConfigError(f"camera.{name}", value, "an integer in [16, 4096] pixels")
        if not 5.0 <= self.fov_deg <= 150.0:
            raise ConfigError("camera.fov_deg", self.fov_deg, "[5, 150] degrees")
        if not 0.0 <= self.smoothing < 1.0:
            raise ConfigError("camera.smoothing", self.smoothing, "[0, 1)")

    def follow(self, pelvis_xy: np.ndarray) -> np.ndarray:
        """Return the followed ground point (F, 2) of every frame, smoothed."""
        out = np.empty_like(pelvis_xy, dtype=float)
        current = np.asarray(pelvis_xy[0], float)
        a = self.smoothing
        for i, p in enumerate(pelvis_xy):
            current = a * current + (1.0 - a) * p
            out[i] = current
        return out


class _View:
    """World -> pixel projection for one frame."""

    NEAR = 0.05

    def __init__(self, cam: Camera, target: np.ndarray):
        self.cam = cam
        self.eye = target + np.asarray(cam.offset, float)
        f = target - self.eye
        f /= np.linalg.norm(f)
        r = np.cross(f, [0.0, 0.0, 1.0])
        r /= np.linalg.norm(r)
        u = np.cross(r, f)
        self.basis = np.stack([r, u, f])  # rows: right, up, forward
        self.focal = (cam.height / 2) / math.tan(math.radians(cam.fov_deg) / 2)

    def to_camera(self, pts: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> camera coordinates (right, up, depth)."""
        return (pts - self.eye) @ self.basis.T

    def to_pixels(self, cpts: np.ndarray) -> np.ndarray:
        """Camera points (..., 3) with depth > 0 -> pixel coordinates (..., 2)."""
        z = cpts[..., 2:3]
        xy = cpts[..., :2] / z * self.focal
        return np.concatenate([self.cam.width / 2 + xy[..., :1], self.cam.height / 2 - xy[..., 1:2]], axis=-1)

    def clip_polygon(self, cpts: np.ndarray) -> np.ndarray:
        """Clip a convex camera-space polygon at the near plane (Sutherland-Hodgman)."""
        out = []
        n = len(cpts)
        for k in range(n):
            a, b = cpts[k], cpts[(k + 1) % n]
            ina, inb = a[2] >= self.NEAR, b[2] >= self.NEAR
            if ina:
                out.append(a)
            if ina != inb:
                t = (self.NEAR - a[2]) / (b[2] - a[2])
                out.append(a + t * (b - a))
        return np.array(out).reshape(-1, 3)


def quaternion_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) given as (w, x, y, z)."""
    w, x, y, z = (q[..., k] for k in range(4))
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def body_colour(name: str) -> tuple:
    """Return the RGB colour of a body by its name: the trunk blue, the left side orange, the right green.

    The NPC's bodies end in _l and _r; a description's links usually say left or
    right (the G1's left_knee_link, Talos's leg_left_4_link); any other link is
    drawn as the trunk.
    """
    if name in _COLOURS:
        return _COLOURS[name]
    low = name.lower()
    if low.endswith("_l") or "left" in low or low.startswith("l_"):
        return _LEFT
    if low.endswith("_r") or "right" in low or low.startswith("r_"):
        return _RIGHT
    return _COLOURS["torso"]


def box_corners(traj, frame: int) -> np.ndarray:
    """Return the world corners (S, 8, 3) of every box of `traj` at `frame`."""
    rot = quaternion_matrices(traj.orientations[frame])[traj.box_body]  # (S, 3, 3)
    local = traj.box_offsets[:, None, :] + 0.5 * traj.box_sizes[:, None, :] * _SIGNS[None]  # (S, 8, 3)
    return np.einsum("sij,skj->ski", rot, local) + traj.positions[frame][traj.box_body][:, None, :]


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points (monotone chain), counter-clockwise."""
    pts = sorted(map(tuple, np.round(points, 9)))
    if len(pts) < 3:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _shade(colour, normal_world: np.ndarray) -> tuple:
    light = max(0.0, float(normal_world @ LIGHT))
    k = 0.45 + 0.55 * light
    return tuple(int(min(255, c * k)) for c in colour)


def _polygon(draw, view, world_pts, fill, outline=None):
    cpts = view.clip_polygon(view.to_camera(world_pts))
    if len(cpts) >= 3:
        px = view.to_pixels(cpts)
        draw.polygon([tuple(p) for p in px], fill=fill, outline=outline)


def _line(draw, view, a, b, fill, width=1):
    ca, cb = view.to_camera(np.array([a, b]))
    near = view.NEAR
    if ca[2] < near and cb[2] < near:
        return
    if ca[2] < near:
        ca = ca + (near - ca[2]) / (cb[2] - ca[2]) * (cb - ca)
    elif cb[2] < near:
        cb = cb + (near - cb[2]) / (ca[2] - cb[2]) * (ca - cb)
    pa, pb = view.to_pixels(np.array([ca, cb]))
    draw.line([tuple(pa), tuple(pb)], fill=fill, width=width)


def _background(cam: Camera) -> Image.Image:
    ramp = np.linspace(0.0, 1.0, cam.height)[:, None]
    rows = (1 - ramp) * np.array(SKY_TOP) + ramp * np.array(SKY_BOTTOM)
    arr = np.repeat(rows[:, None, :], cam.width, axis=1).astype(np.uint8)
    return Image.fromarray(arr, "RGB")


def render_frame(
    traj,
    frame: int,
    cam: Camera = Camera(),
    target=None,
    label: str | None = None,
    background: Image.Image | None = None,
) -> Image.Image:
    """Draw one frame of a trajectory.

    Args:
        traj: the Trajectory.
        frame: frame index.
        cam: the camera.
        target: (x, y) the camera looks at (default: the pelvis at this frame).
        label: text in the top left corner (None: time and distance).
        background: a pre-drawn sky of the camera's size (for speed).

    Returns:
        An RGB image of cam.width x cam.height.
    """
    pelvis = traj.positions[frame][0]
    txy = pelvis[:2] if target is None else np.asarray(target, float)
    view = _View(cam, np.array([txy[0], txy[1], cam.target_height]))
    img = background.copy() if background is not None else _background(cam)
    draw = ImageDraw.Draw(img)

    # ground: a square around the followed point, a grid every 0.5 m (bold every 2 m)
    extent = 14.0
    cx, cy = math.floor(txy[0] / 2) * 2, math.floor(txy[1] / 2) * 2
    quad = np.array(
        [
            [cx - extent, cy - extent, 0],
            [cx + extent, cy - extent, 0],
            [cx + extent, cy + extent, 0],
            [cx - extent, cy + extent, 0],
        ],
        float,
    )
    _polygon(draw, view, quad, GROUND)
    for k in np.arange(-extent, extent + 1e-9, 0.5):
        major = abs(k % 2.0) < 1e-9
        colour, width = (GRID_MAJOR, 2) if major else (GRID, 1)
        _line(draw, view, (cx + k, cy - extent, 0), (cx + k, cy + extent, 0), colour, width)
        _line(draw, view, (cx - extent, cy + k, 0), (cx + extent, cy + k, 0), colour, width)

    corners = box_corners(traj, frame)  # (S, 8, 3)
    # shadows: each box projected straight down, as the hull of its corners
    for box in corners:
        hull = _hull(box[:, :2])
        if len(hull) >= 3:
            _polygon(draw, view, np.column_stack([hull, np.full(len(hull), 0.001)]), SHADOW)

    rot = quaternion_matrices(traj.orientations[frame])[traj.box_body]
    faces = []
    for s, box in enumerate(corners):
        colour = body_colour(traj.body_names[traj.box_body[s]])
        for f, idx in enumerate(_FACES):
            pts = box[list(idx)]
            normal = rot[s] @ _NORMALS[f]
            centre = pts.mean(axis=0)
            if normal @ (centre - view.eye) >= 0:  # facing away
                continue
            depth = float(view.to_camera(centre)[2])
            faces.append((depth, pts, _shade(colour, normal)))
    faces.sort(key=lambda item: -item[0])
    for _, pts, fill in faces:
        outline = tuple(int(c * 0.6) for c in fill)
        _polygon(draw, view, pts, fill, outline)

    if label is None:
        dist = traj.positions[frame][0][0] - traj.positions[0][0][0]
        label = f"t {traj.times[frame]:5.2f} s   x {dist:+.2f} m"
    if label:
        draw.text((8, 6), label, fill=TEXT, font=_font(cam.height))
    return img


def _font(height: int):
    try:
        return ImageFont.load_default(size=max(10, height // 28))
    except TypeError:  # Pillow without FreeType
        return ImageFont.load_default()


def frame_indices(traj, fps: float) -> list[int]:
    """Return the frames shown at `fps` frames per second of simulated time (every k-th frame).

    k = max(1, round(1 / (fps * dt))) with dt the trajectory's frame spacing; the
    last frame is always shown.
    """
    if not fps > 0:
        raise ConfigError("fps", fps, "a number > 0")
    dt = float(traj.times[1] - traj.times[0]) if traj.frames > 1 else 0.02
    step = max(1, round(1.0 / (fps * dt)))
    idx = list(range(0, traj.frames, step))
    if idx[-1] != traj.frames - 1:
        idx.append(traj.frames - 1)
    return idx


def frame_period(traj, fps: float) -> float:
    """Return the seconds of simulated time between two shown frames (real-time playback)."""
    dt = float(traj.times[1] - traj.times[0]) if traj.frames > 1 else 0.02
    return max(1, round(1.0 / (fps * dt))) * dt


def render_frames(traj, cam: Camera = Camera(), fps: float = 25.0, indices=None) -> list[Image.Image]:
    """Render the frames of `frame_indices(traj, fps)` (or `indices`), the camera following the pelvis."""
    idx = frame_indices(traj, fps) if indices is None else list(indices)
    targets = cam.follow(traj.positions[:, 0, :2])
    sky = _background(cam)
    return [render_frame(traj, i, cam, target=targets[i], background=sky) for i in idx]


def write_animation(traj, path, cam: Camera = Camera(), fps: float = 25.0, time_scale: float = 1.0) -> int:
    """Write an animated GIF (.gif) or an MP4 video (.mp4) of the trajectory; return its frame count.

    Args:
        traj: the Trajectory.
        path: output file; the suffix picks the format. Never overwritten.
        cam: the camera (an MP4 needs an even width and height).
        fps: frames per second of simulated time (see frame_indices).
        time_scale: playback speed, 1.0 real time, 2.0 twice as fast.

    Raises:
        ConfigError: unknown suffix, odd MP4 size, bad fps or time_scale.
        FileExistsError: `path` exists.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ConfigError("output", str(path), "a .gif or .mp4 file")
    if not time_scale > 0:
        raise ConfigError("time_scale", time_scale, "a number > 0")
    if suffix == ".mp4" and (cam.width % 2 or cam.height % 2):
        raise ConfigError("camera size", (cam.width, cam.height), "even width and height for MP4")
    if path.exists():
        raise FileExistsError(f"{path} exists (never overwritten)")
    frames = render_frames(traj, cam, fps)
    period = frame_period(traj, fps) / time_scale
    if suffix == ".gif":
        # GIF durations are in 1/100 s: the shown pace is rounded to that
        ms = max(20, int(round(period * 100)) * 10)
        pal = [f.quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE) for f in frames]
        with open(path, "xb") as fh:
            pal[0].save(
                fh, format="GIF", save_all=True, append_images=pal[1:], duration=ms, loop=0, optimize=False, disposal=1
            )
    else:
        import imageio.v2 as imageio

        tmp = path.with_name(path.name + ".part.mp4")
        writer = imageio.get_writer(
            tmp,
            format="FFMPEG",
            fps=1.0 / period,
            codec="libx264",
            quality=7,
            pixelformat="yuv420p",
            macro_block_size=1,
        )
        try:
            for f in frames:
                writer.append_data(np.asarray(f))
        finally:
            writer.close()
        tmp.rename(path)
    return len(frames)


def key_frames(traj, count: int) -> list[int]:
    """Return `count` frame indices spread evenly from the first to the last frame."""
    if not isinstance(count, int) or count < 1:
        raise ConfigError("frames", count, "an integer >= 1")
    return sorted(set(int(round(v)) for v in np.linspace(0, traj.frames - 1, count)))


def write_strip(
    traj, path, cam: Camera = Camera(width=320, height=400), count: int = 6, title: str | None = None
) -> list[int]:
    """Write a PNG of `count` key frames side by side, each centred on the NPC; return their indices.

    Raises:
        FileExistsError: `path` exists.
    """
    path = Path(path)
    if path.exists():
        raise FileExistsError(f"{path} exists (never overwritten)")
    idx = key_frames(traj, count)
    sky = _background(cam)
    x0 = traj.positions[0, 0, 0]
    tiles = [
        render_frame(
            traj, i, cam, background=sky, label=f"t {traj.times[i]:.2f} s  x {traj.positions[i, 0, 0] - x0:+.2f} m"
        )
        for i in idx
    ]
    head = 0 if title is None else max(18, cam.height // 16)
    strip = Image.new("RGB", (cam.width * len(tiles), cam.height + head), (255, 255, 255))
    for k, tile in enumerate(tiles):
        strip.paste(tile, (k * cam.width, head))
        if k:
            ImageDraw.Draw(strip).line(
                [(k * cam.width, head), (k * cam.width, head + cam.height)], fill=(255, 255, 255), width=2
            )
    if title:
        ImageDraw.Draw(strip).text((6, 2), title, fill=TEXT, font=_font(head * 28 // 20))
    with open(path, "xb") as fh:
        strip.save(fh, format="PNG", optimize=True)
    return idx
