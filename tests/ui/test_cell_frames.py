"""Issue 21: ``lsys-studio frames`` writes the 3D view as PNG frames (and a video) headless, for a turtle
program and a cell program; the rendered image of a developed reaction-diffusion grid is not uniform.

The frames command runs in a process with no display (EGL off screen). The reaction-diffusion checks use
the program on a 32 x 32 grid (the equations are the same for every cell; tests/thesis explains why the
spots, about 8 cells apart, do not depend on the grid's size).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from PySide6.QtGui import QImage

from lsys_studio.interpret.cell_grid import dominant_wavelength
from lsys_studio.interpret.cell_scene import cell_scene
from lsys_studio.interpret.select import development_for
from lsys_studio.lang.cell_parser import parse_cell

REPO = Path(__file__).resolve().parents[2]
RD = REPO / "grammars" / "cell_reaction_diffusion.cell"
BACKGROUND = np.array([0x10, 0x14, 0x18])


def rd_text(size: int) -> str:
    return RD.read_text().replace("ReactionDiffusion(128, 128)", f"ReactionDiffusion({size}, {size})")


def frames(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    env["PYTHONPATH"] = str(REPO)
    return subprocess.run([sys.executable, "-m", "lsys_studio.cli", "frames", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)


def sizes(folder: Path) -> list[tuple[int, int]]:
    return [(QImage(str(p)).width(), QImage(str(p)).height()) for p in sorted(folder.glob("frame_*.png"))]


def test_frames_of_a_turtle_program_headless_with_a_video(tmp_path):
    out, video = tmp_path / "plant", tmp_path / "plant.mp4"
    done = frames(str(REPO / "grammars" / "turtle_plant_3d.lsys"), "--fps", "4", "--from", "0", "--to", "4",
                  "--size", "320x200", "-o", str(out), "--video", str(video))
    assert done.returncode == 0, done.stderr
    assert sizes(out) == [(320, 200)] * 9  # 4 beats at 120 bpm = 2 s at 4 fps: frames 0..8
    assert "9/9" in done.stderr  # the progress bar reached its end
    assert video.stat().st_size > 1000
    import imageio.v2 as imageio

    reader = imageio.get_reader(str(video))
    assert sum(1 for _ in reader) == 9
    last = QImage(str(out / "frame_00008.png"))
    assert len({last.pixel(x, y) for x in range(0, 320, 5) for y in range(0, 200, 5)}) > 3  # a plant drawn


def test_frames_of_a_cell_program(tmp_path):
    program = tmp_path / "rd16.cell"
    program.write_text(rd_text(16))
    out = tmp_path / "rd"
    done = frames(str(program), "--fps", "2", "--to", "40", "--size", "200x160", "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert sizes(out) == [(200, 160)] * 11  # 40 beats at the program's 480 bpm = 5 s at 2 fps
    assert str(len(sizes(out))) in done.stdout


def test_frames_refuses_bad_inputs_with_clear_messages(tmp_path):
    plant = str(REPO / "grammars" / "turtle_plant_3d.lsys")
    too_many = frames(plant, "--fps", "240", "--to", "100000", "-o", str(tmp_path / "x"))
    assert too_many.returncode != 0 and "at most 20,000" in too_many.stderr and "Traceback" not in too_many.stderr
    huge = frames(plant, "--size", "9000x10", "-o", str(tmp_path / "y"))
    assert huge.returncode != 0 and "--size" in huge.stderr and "Traceback" not in huge.stderr
    onto = frames(plant, "-o", str(tmp_path / "z"), "--video", plant)
    assert onto.returncode != 0 and "Traceback" not in onto.stderr
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_the_image_of_a_developed_reaction_diffusion_grid_is_not_uniform():
    from ui.scene_canvas import SceneRenderer, frame_bounds

    world = development_for(parse_cell(rd_text(32), RD.name))
    world.develop(2500.5)
    scene = cell_scene(world, 2500.5)
    renderer = SceneRenderer((512, 512), qt_fallback=False)
    try:
        renderer.load(scene)
        renderer.face_on()
        renderer.fit(frame_bounds(scene))
        rgb = renderer.render()[..., :3].astype(float)
    finally:
        renderer.close()
    ys, xs = np.nonzero(np.abs(rgb - BACKGROUND).sum(axis=2) > 30)
    grid = rgb[ys.min():ys.max() + 1, xs.min():xs.max() + 1]
    assert abs(grid.shape[0] - grid.shape[1]) <= 2  # the square grid, face on
    n = 32
    centres = ((np.arange(n) + 0.5) * grid.shape[0] / n).astype(int)
    cells = grid[centres[:, None], centres[None, :]]  # one pixel per cell
    assert cells.std(axis=(0, 1)).mean() > 20, "the grid's colours hardly vary"
    luminance = cells @ [0.299, 0.587, 0.114]
    assert 6.0 <= dominant_wavelength(luminance) <= 11.0  # Turing spots about 8 cells apart


def test_the_studio_exports_the_3d_view_as_frames_and_a_video(make_window, qtbot, tmp_path):
    window = make_window(REPO / "grammars" / "turtle_plant_3d.lsys")
    out = tmp_path / "plant"
    out.mkdir()
    job = window.export_frames(str(out), fps=1, size=(160, 120))
    with qtbot.waitSignal(job.finished, timeout=240_000) as done:
        pass
    ok, message = done.args
    assert ok, message
    frames_written = sizes(out)
    assert frames_written and set(frames_written) == {(160, 120)}
    assert (out / "plant.mp4").stat().st_size > 500
    assert any(message in row for row in map(str, window.messages.rows()))
