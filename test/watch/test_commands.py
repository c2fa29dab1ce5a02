"""`npc-ga render` and `npc-ga export-motion` from a genome file and a real run's bag."""

from PIL import Image

from npc_ga.cli import main
from npc_ga.watch.bvh import parse_bvh


def test_render_gif_mp4_and_strip(genome_file, tmp_path, capsys):
    assert (
        main(
            [
                "render",
                str(genome_file),
                "-o",
                str(tmp_path / "w.gif"),
                "--width",
                "96",
                "--height",
                "64",
                "--strip",
                str(tmp_path / "s.png"),
                "--frames",
                "3",
                "--strip-width",
                "80",
                "--strip-height",
                "100",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "reproduces the recorded evaluation exactly" in out
    with Image.open(tmp_path / "w.gif") as gif:
        assert gif.size == (96, 64)
    with Image.open(tmp_path / "s.png") as png:
        assert png.size[0] == 3 * 80 and png.size[1] > 100  # a title line above the tiles
    assert (
        main(
            [
                "render",
                str(genome_file),
                "-o",
                str(tmp_path / "w.mp4"),
                "--width",
                "96",
                "--height",
                "64",
                "--time-scale",
                "2",
            ]
        )
        == 0
    )
    assert (tmp_path / "w.mp4").stat().st_size > 0


def test_render_needs_an_output_and_never_overwrites(genome_file, tmp_path, capsys):
    assert main(["render", str(genome_file)]) == 2
    (tmp_path / "w.gif").write_bytes(b"x")
    assert main(["render", str(genome_file), "-o", str(tmp_path / "w.gif")]) == 2
    assert "exists" in capsys.readouterr().err


def test_export_motion_from_a_bag(real_bag, tmp_path, capsys):
    assert main(["export-motion", str(real_bag), "--best", "-o", str(tmp_path / "w.bvh"), "--scale", "100"]) == 0
    assert "12 joints, 39 channels" in capsys.readouterr().out
    bvh = parse_bvh(tmp_path / "w.bvh")
    assert bvh.channel_count == 39 and len(bvh.motion) > 1


def test_export_motion_of_a_saved_trajectory(trajectory, tmp_path):
    trajectory.save(tmp_path / "t.npz")
    assert main(["export-motion", str(tmp_path / "t.npz"), "-o", str(tmp_path / "t.bvh"), "--up", "z"]) == 0
    assert len(parse_bvh(tmp_path / "t.bvh").motion) == trajectory.frames
