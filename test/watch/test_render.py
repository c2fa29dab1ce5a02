"""Headless rendering: frame counts, sizes, pace, and that the NPC and the ground are in the picture."""

import numpy as np
import pytest
from PIL import Image

from npc_ga.errors import ConfigError
from npc_ga.watch.render import (
    GROUND,
    Camera,
    body_colour,
    frame_indices,
    key_frames,
    render_frame,
    write_animation,
    write_strip,
)

CAM = Camera(width=160, height=120)


def _has_colour(img: Image.Image, rgb) -> float:
    """Fraction of pixels of the hue of `rgb` at any shading (shading scales the RGB vector)."""
    a = np.asarray(img, float)
    c = np.asarray(rgb, float)
    cos = (a / (np.linalg.norm(a, axis=2, keepdims=True) + 1e-9)) @ (c / np.linalg.norm(c))
    return float((cos > 0.995).mean())


def test_frame_indices_follow_fps(trajectory):
    idx = frame_indices(trajectory, 25.0)  # control step 0.02 s: every 2nd frame
    assert idx[:3] == [0, 2, 4] and idx[-1] == trajectory.frames - 1
    assert frame_indices(trajectory, 50.0) == list(range(trajectory.frames))
    with pytest.raises(ConfigError):
        frame_indices(trajectory, 0)


def test_gif_has_the_expected_frames_size_and_pace(trajectory, tmp_path):
    n = write_animation(trajectory, tmp_path / "w.gif", CAM, fps=25)
    assert n == len(frame_indices(trajectory, 25))
    with Image.open(tmp_path / "w.gif") as gif:
        assert gif.size == (160, 120)
        assert gif.n_frames == n
        assert gif.info["duration"] == 40
    write_animation(trajectory, tmp_path / "fast.gif", CAM, fps=25, time_scale=2.0)
    with Image.open(tmp_path / "fast.gif") as gif:
        assert gif.n_frames == n and gif.info["duration"] == 20  # only the pace changes


def test_mp4_has_the_expected_frames_and_size(trajectory, tmp_path):
    import imageio.v2 as imageio
    import imageio_ffmpeg

    n = write_animation(trajectory, tmp_path / "w.mp4", CAM, fps=25)
    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "w.mp4"))
    assert frames == n
    assert secs == pytest.approx(n * 0.04, abs=0.05)
    first = imageio.get_reader(tmp_path / "w.mp4").get_data(0)
    assert first.shape == (120, 160, 3)


def test_mp4_needs_even_size_and_outputs_are_never_overwritten(trajectory, tmp_path):
    with pytest.raises(ConfigError, match="even"):
        write_animation(trajectory, tmp_path / "x.mp4", Camera(width=161, height=120))
    with pytest.raises(ConfigError, match=".gif or .mp4"):
        write_animation(trajectory, tmp_path / "x.avi", CAM)
    (tmp_path / "taken.gif").write_bytes(b"x")
    with pytest.raises(FileExistsError):
        write_animation(trajectory, tmp_path / "taken.gif", CAM)
    assert (tmp_path / "taken.gif").read_bytes() == b"x"


def test_strip_shows_the_npc_and_the_ground_in_every_tile(trajectory, tmp_path):
    cam = Camera(width=120, height=150)
    idx = write_strip(trajectory, tmp_path / "s.png", cam, count=4)
    assert idx == key_frames(trajectory, 4) and idx[0] == 0 and idx[-1] == trajectory.frames - 1
    with Image.open(tmp_path / "s.png") as png:
        assert png.size == (4 * 120, 150)
        strip = png.convert("RGB")
    for k in range(4):
        tile = strip.crop((k * 120, 0, (k + 1) * 120, 150))
        assert _has_colour(tile, body_colour("pelvis")) > 0.002  # trunk visible
        assert _has_colour(tile, body_colour("thigh_l")) > 0.001  # left limbs visible
        bottom = tile.crop((0, 110, 120, 150))
        assert _has_colour(bottom, GROUND) > 0.3  # ground under the NPC


def test_the_camera_follows_the_pelvis(trajectory):
    # the NPC's pixels stay near the image centre however far it walked
    for f in (0, trajectory.frames - 1):
        img = np.asarray(render_frame(trajectory, f, CAM, label=""), float)
        c = np.asarray(body_colour("torso"), float)
        cos = (img / (np.linalg.norm(img, axis=2, keepdims=True) + 1e-9)) @ (c / np.linalg.norm(c))
        cols = np.nonzero((cos > 0.995).any(axis=0))[0]
        assert len(cols) and abs(cols.mean() - 80) < 40


def test_bad_camera_is_refused():
    with pytest.raises(ConfigError, match="camera.width"):
        Camera(width=8)
    with pytest.raises(ConfigError, match="camera.smoothing"):
        Camera(smoothing=1.0)
