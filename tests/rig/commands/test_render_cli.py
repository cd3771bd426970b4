"""The render, video, storyboard and play commands on the default head and a SPEC 7 script."""
from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from rig.cli import main


@pytest.fixture
def script(tmp_path, spec7_facial):
    path = tmp_path / "spec7.txt"
    path.write_text(spec7_facial, encoding="utf-8")
    return path


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("command", ["render", "video", "storyboard", "play"])
def test_missing_script_is_one_line_and_exit_2(command, tmp_path, capsys):
    out = {"render": tmp_path / "frames", "video": tmp_path / "v.mp4",
           "storyboard": tmp_path / "s.png", "play": tmp_path / "p.mp4"}[command]
    assert main([command, str(tmp_path / "nope.txt"), "--out", str(out)]) == 2
    line = one_line_error(capsys)
    assert "nope.txt" in line and "not found" in line


def test_render_writes_numbered_frames(script, tmp_path, capsys):
    out = tmp_path / "frames"
    assert main(["render", str(script), "--out", str(out), "--frames", "10:12", "--size", "64x48"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["frame_0010.png", "frame_0011.png", "frame_0012.png"]
    image = iio.imread(out / "frame_0011.png")
    assert image.shape == (48, 64, 3)
    assert "3 frames" in capsys.readouterr().out


def test_render_colours_and_defaults_file(script, tmp_path):
    defaults = tmp_path / "faces.defaults"
    defaults.write_text("XMAX 40\nBCOLOR 0.0 0.5 0.0\n", encoding="utf-8")
    out = tmp_path / "frames"
    assert main(["render", str(script), "--out", str(out), "--frames", "10",
                 "--defaults", str(defaults)]) == 0
    image = iio.imread(out / "frame_0010.png")
    assert image.shape == (40, 40, 3)                       # XMAX, square
    assert tuple(image[0, 0]) == (0, 128, 0)                # BCOLOR
    assert main(["render", str(script), "--out", str(out), "--frames", "10", "--size", "32x32",
                 "--defaults", str(defaults), "--background-color", "1,0,0"]) == 0
    assert tuple(iio.imread(out / "frame_0010.png")[0, 0]) == (255, 0, 0)   # option wins


@pytest.mark.parametrize("args, message", [
    (["--frames", "40:50"], "outside the sequence"),
    (["--frames", "x"], "expected A:B"),
    (["--size", "big"], "WIDTHxHEIGHT"),
    (["--skin-color", "1,2"], "R,G,B"),
    (["--mode", "wire", "--skin-color", "1.5,0,0"], "[0, 1]"),
    (["--beard", "2"], "--beard must be between 0 and 1"),
])
def test_bad_options_are_one_line_errors(args, message, script, tmp_path, capsys):
    assert main(["render", str(script), "--out", str(tmp_path / "f"), "--size", "32x32", *args]) == 2
    assert message in one_line_error(capsys)


def test_look_and_beard_options(script, tmp_path):
    """--look faces draws the thesis look, the default the natural one; --beard darkens the
    chin in the natural look only."""
    from faces_core import load_head
    from faces_core.animate.animation import load_animation
    from faces_core.render import Renderer
    from faces_core.render.frames import frame_tint

    args = ["--frames", "12", "--size", "128x128"]
    for name, extra in (("natural", []), ("faces", ["--look", "faces"]), ("beard", ["--beard", "1"])):
        assert main(["render", str(script), "--out", str(tmp_path / name), *args, *extra]) == 0
    natural, faces, beard = (iio.imread(tmp_path / d / "frame_0012.png").astype(int)
                             for d in ("natural", "faces", "beard"))
    assert np.abs(natural - faces).mean() > 3
    head = load_head()
    with Renderer(head, (128, 128), look="faces") as r:
        frame, state = load_animation(script, head=head).frame(12)
        assert np.array_equal(r.render(frame, tint=frame_tint(state)), faces)
    chin = head.positions[head.landmarks["chin"]]
    with Renderer(head, (128, 128)) as r:
        x, y = r.camera.project(chin[None, :] + [0.0, 0.03, 0.0], (128, 128)).round().astype(int)[0]
    darker = (natural[y - 2:y + 3, x - 2:x + 3] - beard[y - 2:y + 3, x - 2:x + 3]).mean()
    assert darker > 3
    assert np.array_equal(natural[:20], beard[:20])     # the brow and above are untouched


def test_script_errors_name_file_and_line(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("EXPR 4 surprise\nSTART_FRAME ten\nEND_FRAME 11\nSTART_TENSION 0.3\n"
                   "END_TENSION 0.9\n", encoding="utf-8")
    assert main(["render", str(bad), "--out", str(tmp_path / "f")]) == 2
    assert "bad.txt:2" in one_line_error(capsys)


def test_video_command_gif(script, tmp_path):
    out = tmp_path / "take.gif"
    assert main(["video", str(script), "--out", str(out), "--frames", "23:27", "--size", "64x64",
                 "--fps", "10"]) == 0
    frames = iio.imread(out, index=None)
    assert frames.shape[:3] == (5, 64, 64)   # happiness rises over every one of these frames


def test_storyboard_command(script, tmp_path):
    out = tmp_path / "board.png"
    assert main(["storyboard", str(script), "--out", str(out), "--frames", "18:23", "--columns", "3",
                 "--size", "40x40", "--mode", "wire"]) == 0
    sheet = iio.imread(out)
    from faces_core.render.storyboard import GAP, LABEL_HEIGHT

    assert sheet.shape[:2] == (GAP + 2 * (40 + LABEL_HEIGHT + GAP), GAP + 3 * (40 + GAP))


def test_storyboard_must_be_png(script, tmp_path, capsys):
    assert main(["storyboard", str(script), "--out", str(tmp_path / "board.jpg")]) == 2
    assert "PNG" in one_line_error(capsys)


def test_play_without_display_writes_a_video(script, tmp_path, monkeypatch, capsys):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.chdir(tmp_path)
    assert main(["play", str(script), "--frames", "23:25", "--size", "32x32", "--reverse"]) == 0
    captured = capsys.readouterr()
    assert "no display" in captured.err
    out = tmp_path / "spec7_playback.mp4"
    assert str(out.name) in captured.out and out.is_file()


def test_play_through_a_dummy_window(script, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    assert main(["play", str(script), "--frames", "23:25", "--size", "32x32", "--fps", "200",
                 "--cycles", "2", "--reverse"]) == 0
    assert "played 8 frames" in capsys.readouterr().out     # 23 24 25 24, twice


def test_every_command_has_examples(capsys):
    for command in ("render", "video", "storyboard", "play", "demo"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert "examples:" in capsys.readouterr().out


def test_blush_in_a_script_reaches_the_image(tmp_path):
    script = tmp_path / "blush.txt"
    script.write_text("BLUSH\nSTART_FRAME 0\nEND_FRAME 2\nSTART_TENSION 0.0\nEND_TENSION 1.0\n",
                      encoding="utf-8")
    out = tmp_path / "frames"
    assert main(["render", str(script), "--out", str(out), "--size", "96x96"]) == 0
    plain = iio.imread(out / "frame_0000.png").astype(int)
    blush = iio.imread(out / "frame_0002.png").astype(int)
    redder = (blush[..., 0] - blush[..., 1]) - (plain[..., 0] - plain[..., 1])
    assert (redder > 20).sum() > 10
    assert np.abs(blush - plain).max(axis=2)[:10].max() <= 1   # the background did not change


def test_render_another_head_file(script, tmp_path):
    from faces_core import load_head, write_head

    head = load_head()
    head.positions = (head.positions * 0.5).astype(head.positions.dtype)   # a small head
    head.muscles = []
    path = tmp_path / "small.head"
    write_head(head, path)
    out_small, out_default = tmp_path / "small", tmp_path / "default"
    assert main(["render", str(script), "--out", str(out_small), "--frames", "10", "--size", "64x64",
                 "--head", str(path)]) == 0
    assert main(["render", str(script), "--out", str(out_default), "--frames", "10", "--size", "64x64"]) == 0
    small = iio.imread(out_small / "frame_0010.png").astype(int)
    default = iio.imread(out_default / "frame_0010.png").astype(int)
    bg = small[0, 0]
    covered = lambda im: (np.abs(im - bg).max(axis=2) > 3).mean()  # noqa: E731
    assert covered(small) < 0.5 * covered(default)


def test_missing_head_file_is_one_line(script, tmp_path, capsys):
    assert main(["render", str(script), "--out", str(tmp_path / "f"), "--head", str(tmp_path / "x.head")]) == 2
    assert "x.head" in one_line_error(capsys)


@pytest.fixture
def wide_head_scripts(tmp_path):
    """A conformation script from the default head to a wider copy of it, beside the copy."""
    from faces_core.head.files import write_head
    from faces_core.head.load import load_head

    wide = load_head()
    wide.positions = (wide.positions * np.array([1.25, 1.0, 1.0], dtype=np.float32)).astype(np.float32)
    write_head(wide, tmp_path / "wide.head")
    morph = tmp_path / "widen.txt"
    morph.write_text("FROM default\nTO wide\nSTART_FRAME 0\nEND_FRAME 20\nLAW linear\n", encoding="utf-8")
    return morph, tmp_path / "wide.head"


def face_width(image: np.ndarray) -> int:
    """Columns of the image the head covers (anything off the background colour)."""
    covered = np.any(np.abs(image.astype(int) - image[0, 0].astype(int)).sum(axis=2) > 30, axis=0)
    return int(covered.sum())


def test_render_plays_a_facial_and_a_conformation_script_together(script, wide_head_scripts, tmp_path):
    morph, wide = wide_head_scripts
    # the faces look: the natural one bakes its occlusion and strands on the head it starts from
    args = ["--frames", "23", "--size", "96x96", "--samples", "0", "--look", "faces"]
    assert main(["render", str(script), str(morph), "--out", str(tmp_path / "both"), *args]) == 0
    assert main(["render", str(script), "--out", str(tmp_path / "facial"), "--head", str(wide), *args]) == 0
    assert main(["render", str(script), "--out", str(tmp_path / "plain"), *args]) == 0
    both, on_wide, plain = (iio.imread(tmp_path / d / "frame_0023.png") for d in ("both", "facial", "plain"))
    # By frame 23 the metamorphosis is over: the facial script plays on the wide head.
    assert np.abs(both.astype(int) - on_wide.astype(int)).max() <= 2
    assert face_width(both) > face_width(plain) + 5
    # Half way through it, the head is between the two.
    assert main(["render", str(morph), str(script), "--out", str(tmp_path / "mid"), "--frames", "10",
                 "--size", "96x96", "--samples", "0"]) == 0
    assert face_width(plain) < face_width(iio.imread(tmp_path / "mid" / "frame_0010.png")) < face_width(on_wide)


@pytest.mark.parametrize("command", ["video", "storyboard", "play"])
def test_every_render_command_takes_several_scripts(command, script, wide_head_scripts, tmp_path, monkeypatch):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(name, raising=False)
    morph, _ = wide_head_scripts
    out = {"video": tmp_path / "v.gif", "storyboard": tmp_path / "s.png", "play": tmp_path / "p.gif"}[command]
    assert main([command, str(script), str(morph), "--out", str(out), "--frames", "0:3", "--size", "32x32"]) == 0
    assert out.is_file()


def test_a_missing_second_script_is_named(script, tmp_path, capsys):
    assert main(["render", str(script), str(tmp_path / "gone.txt"), "--out", str(tmp_path / "f")]) == 2
    line = one_line_error(capsys)
    assert "gone.txt" in line and "not found" in line


def test_render_supersampled_frames_are_the_large_frame_averaged_down(script, tmp_path):
    from faces_core.render.supersample import downsample

    big, fine = tmp_path / "big", tmp_path / "fine"
    common = ["--frames", "10", "--samples", "0"]
    assert main(["render", str(script), "--out", str(big), *common, "--size", "192x144"]) == 0
    assert main(["render", str(script), "--out", str(fine), *common, "--size", "64x48", "--supersample", "3"]) == 0
    large, small = (iio.imread(d / "frame_0010.png") for d in (big, fine))
    assert small.shape == (48, 64, 3)
    assert np.array_equal(small, downsample(large, 3))
    # every 3x3 block averaged: the outline has shades between face and background
    assert not np.array_equal(small, large[::3, ::3])


def test_render_supersample_factor_out_of_range_is_one_line(script, tmp_path, capsys):
    assert main(["render", str(script), "--out", str(tmp_path / "f"), "--supersample", "20"]) == 2
    assert "supersampling factor" in one_line_error(capsys)
