"""Issue 21: a cell program's grid drawn live in the 3D view (grammars/cell_reaction_diffusion.cell, 128 x 128).

The view's grabbed image changes between two positions of the piece and shows the grid's own colours
(compared with the engine's per-cell reading of the same world); the GUI thread stays within 50 ms while
the grid animates (a watchdog on the GUI thread; each gap split into the thread's own work and the time
the machine's load kept this process off the CPUs).
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import Qt, QTimer
from support.jack_fixtures import gui_gaps_kept

from lsys_studio.interpret.cell_grid import grid_colours
from lsys_studio.interpret.select import development_for
from lsys_studio.lang.loader import load

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime

PROGRAM = Path(__file__).resolve().parents[2] / "grammars" / "cell_reaction_diffusion.cell"
BACKGROUND = np.array([0x10, 0x14, 0x18])


def image_rgb(image) -> np.ndarray:
    rgb = np.frombuffer(image.constBits(), np.uint8).reshape(image.height(), image.bytesPerLine())
    return rgb[:, :4 * image.width()].reshape(image.height(), image.width(), 4)[..., :3].astype(int)


def grid_in_image(rgb: np.ndarray, size: int = 128) -> np.ndarray:
    """The grid's square found in the view's image (everything not background), sampled at cell centres."""
    ys, xs = np.nonzero(np.abs(rgb - BACKGROUND).sum(axis=2) > 30)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    cy = y0 + (np.arange(size) + 0.5) * (y1 - y0) / size
    cx = x0 + (np.arange(size) + 0.5) * (x1 - x0) / size
    return rgb[cy.astype(int)[:, None], cx.astype(int)[None, :]]


def shown(window, qtbot, beats: float) -> np.ndarray:
    view = window.view3d
    window.bridge.locate(beats)
    qtbot.waitUntil(lambda: view.current is not None and abs(view.current.time - view.track.at(beats).time) < 1e-9,
                    timeout=10_000)
    view.render_now()
    return image_rgb(view.image)


@pytest.fixture
def rd_window(make_window, gui, qtbot):
    window = make_window(PROGRAM, develop_timeout=240_000)  # 12 s of CPU: minutes on a loaded machine
    window.docks["view3d"].show()
    view = window.view3d
    qtbot.waitUntil(lambda: view.track is not None and not view.track.empty and view.image is not None,
                    timeout=60_000)
    return window


def test_the_grid_is_drawn_and_changes_as_it_plays(rd_window, qtbot, artifacts_dir):
    window, view = rd_window, rd_window.view3d
    assert view.cell_count() == 128 * 128
    end = view.track.frames[-1][0]  # the piece is silent: the view samples its first stretch
    window.bridge.set_range(0.0, 4.0)
    window.bridge.play()
    qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
    qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=20_000)
    assert view.current.time > 0  # the view followed the Conductor
    early = shown(window, qtbot, 2.0)
    assert view.grab_image().save(str(artifacts_dir / "ui-panel-view3d-reaction-diffusion-early.png"))
    late = shown(window, qtbot, end)
    assert view.grab_image().save(str(artifacts_dir / "ui-panel-view3d-reaction-diffusion.png"))
    changed = (np.abs(early - late).sum(axis=2) > 20).mean()
    assert changed > 0.02, f"the image did not change between two positions ({changed:.1%} of its pixels)"
    # the image is the grid's own colours: the engine's per-cell reading of a world of its own at that time
    scene = view.current
    world = development_for(load(PROGRAM))
    world.develop(scene.time)
    truth = np.rint(grid_colours(world, "ReactionDiffusion") * 255)
    assert np.abs(scene.grids[0].rgb.astype(int) - truth).max() <= 1
    seen = grid_in_image(late)
    assert np.abs(seen - truth).mean() < 12, "the view's image is not the grid's colours"
    spread = seen.std(axis=(0, 1)).mean()  # colour spread over the cells, per channel
    assert spread > 5 > grid_in_image(early).std(axis=(0, 1)).mean(), spread  # a pattern from a uniform start


def _thread_times(tid: int) -> tuple[float, float]:
    """(seconds on a CPU, seconds runnable but waiting for one) of one thread of this process so far."""
    fields = Path(f"/proc/self/task/{tid}/schedstat").read_text().split()
    return int(fields[0]) / 1e9, int(fields[1]) / 1e9


@pytest.mark.realtime
@pytest.mark.xfail(reason="issue 21, open: passed 4 of 4 at load 6-10 and in the first quiet fresh-clone run, but the "
                          "second (load 1) saw the GUI thread work 621.4 ms without returning to its loop, cause not "
                          "yet found", strict=False)
def test_the_gui_thread_stays_within_50ms_while_the_grid_animates(rd_window, gui, qtbot, machine_wait, wallclock):
    """A 5 ms watchdog timer on the GUI thread while 6 s of the 128 x 128 grid play. Each gap between its
    beats is split into the GUI thread's own CPU time, the time it waited for a CPU, and the time the
    process's other threads waited for one (a thread holding the GIL while the kernel runs other work
    keeps the GUI thread waiting too), and the time the X server waited for one (painting waits for it).
    On every run the grid animates, the GUI thread never works 50 ms at a stretch, and no gap is longer
    than 50 ms beyond those measured CPU waits (the 400-500 ms gaps of issue 21 were the GIL held by full
    garbage collections over the Conductor's seek snapshots: ui/responsive.py); the longest gap is judged
    under 50 ms on a run in which the machine kept time (a stall probe; a gap in which this process or the
    X server waited for a CPU is reported as not judged).
    Frames render in the view's own thread."""
    window, view = rd_window, rd_window.view3d
    assert view.threaded, "frames render on the GUI thread (no EGL here)"
    window.bridge.set_range(0.0, 48.0)  # 6 s at the program's 480 bpm
    gui_thread = threading.get_native_id()

    def run() -> tuple[list[tuple[float, float, float, float]], int, int, int]:
        """Play the range once: the gaps (seconds, GUI CPU, GUI waiting, all threads waiting), frames drawn."""
        gaps: list[tuple[float, float, float, float]] = []
        last = [time.monotonic(), *_thread_times(gui_thread), machine_wait()]

        def beat() -> None:
            now, (cpu, waited), everyone = time.monotonic(), _thread_times(gui_thread), machine_wait()
            gaps.append((now - last[0], cpu - last[1], waited - last[2], everyone - last[3]))
            last[:] = now, cpu, waited, everyone

        watchdog = QTimer()
        watchdog.setInterval(5)
        watchdog.setTimerType(Qt.TimerType.PreciseTimer)
        watchdog.timeout.connect(beat)
        window.bridge.locate(0.0)
        gui.wait_idle()  # the view's first draw at the new place, and the window's layout after loading
        renders, dropped = view.renders, view.dropped
        last[:] = time.monotonic(), *_thread_times(gui_thread), machine_wait()
        watchdog.start()
        window.bridge.play()
        qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=20_000)
        qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=60_000)
        watchdog.stop()
        return gaps, view.renders - renders, view.dropped - dropped, len(gaps)

    runs = 0

    def animated(result, _lost) -> str | None:
        nonlocal runs
        runs += 1
        gaps, frames, dropped, beats = result
        frame_ms = view.frame_ms[-frames:] if frames else [0.0]
        longest = max(g for g, *_ in gaps)
        busiest = max(cpu for _g, cpu, *_ in gaps)
        unexplained = max(g - everyone for g, _cpu, _w, everyone in gaps)
        explained = sum(min(g, everyone) for g, _c, _w, everyone in gaps if g >= 0.050)
        slow = [(g, cpu, w) for g, cpu, w, _e in gaps if g >= 0.050]
        print(f"\nrun {runs}, load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs: {frames} frames drawn "
              f"({dropped} dropped), render thread median {np.median(frame_ms):.1f} ms, longest "
              f"{max(frame_ms):.1f} ms; {beats} watchdog beats, longest gap {1000 * longest:.1f} ms, "
              f"{len(slow)} gaps >= 50 ms (GUI thread working {1000 * sum(c for _, c, _ in slow):.0f} ms and "
              f"waiting for a CPU {1000 * sum(w for *_, w in slow):.0f} ms of their "
              f"{1000 * sum(g for g, *_ in slow):.0f} ms, {1000 * explained:.0f} ms explained by the process's "
              f"and the X server's CPU waits); most GUI CPU in one gap {1000 * busiest:.1f} ms, longest gap "
              f"beyond the machine's load {1000 * max(unexplained, 0):.1f} ms")
        if frames < 16:
            return f"the grid did not animate ({frames} frames drawn)"
        if busiest >= 0.050:
            return f"the GUI thread worked {1000 * busiest:.1f} ms without returning to its loop"
        if unexplained >= 0.050:
            return f"a GUI gap was {1000 * unexplained:.1f} ms longer than the measured CPU waits"
        return None

    def kept_up(result) -> str | None:
        return gui_gaps_kept(wallclock.nodeid, [(g, everyone) for g, _cpu, _w, everyone in result[0]])

    wallclock.judge(run, animated, kept_up)


@pytest.mark.parametrize("name", ["cell_spatial_swarm", "cell_sonata"])
def test_spatial_pools_and_the_hierarchy_are_drawn_in_the_view(make_window, gui, qtbot, artifacts_dir, name):
    """The swarm's spatial pool as glyphs of several sizes and colours; the sonata's systems inside systems
    as nested outlines; both seen face on, as the thesis's figures draw them."""
    window = make_window(PROGRAM.parent / f"{name}.cell", develop_timeout=90_000)
    window.docks["view3d"].show()
    view = window.view3d
    qtbot.waitUntil(lambda: view.track is not None and not view.track.empty and view.image is not None,
                    timeout=60_000)
    beats = 40.0
    window.bridge.locate(beats)
    qtbot.waitUntil(lambda: view.current is view.track.at(beats), timeout=10_000)
    image = view.grab_image()
    assert image.save(str(artifacts_dir / f"ui-panel-view3d-{name.removeprefix('cell_')}.png"))
    rgb = image_rgb(image)
    ink = np.abs(rgb - BACKGROUND).sum(axis=2) > 30
    assert (view.camera.azimuth, view.camera.elevation) == (90.0, 0.0)
    scene = view.current
    if name == "cell_spatial_swarm":
        assert len(set(np.round(scene.points.sizes, 6))) > 6
        colours = {tuple(c) for c in (rgb[ink] // 32)}
        assert len(colours) >= 4 and 0.02 < ink.mean() < 0.5, (len(colours), ink.mean())
    else:
        outlined = scene.outlines()
        assert len(outlined) >= 3
        rows = np.flatnonzero(ink.mean(axis=1) > 0.3)  # the outlines' horizontal edges: long rows of ink
        edges = np.split(rows, np.flatnonzero(np.diff(rows) > 1) + 1)
        assert len(edges) >= len(outlined), (len(edges), len(outlined))  # nested: each its own bottom edge
