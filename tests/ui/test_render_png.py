"""The piano roll drawn without a window (``lsys-studio render --pianoroll``), and the engine/GUI split."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

from PySide6.QtGui import QImage


def test_render_png_draws_the_piano_roll_without_a_screen(tmp_path, gui):
    out = tmp_path / "roll.png"
    script = textwrap.dedent(f"""
        from pathlib import Path
        from lsys_studio.lang.loader import load
        from lsys_studio.interpret.select import development_for, perform
        from ui.pianoroll import render_png
        perf = perform(development_for(load(Path({str(gui.example_piece())!r}))))
        render_png(perf, {str(out)!r}, 1200, 700)
        print(len(perf.notes()))
    """)
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert int(done.stdout.split()[-1]) > 0
    image = QImage(str(out))
    assert (image.width(), image.height()) == (1200, 700)
    colours = {image.pixel(x, y) for x in range(0, 1200, 7) for y in range(0, 700, 7)}
    assert len(colours) > 5  # notes, bands, axes: not a blank page
    assert not list(tmp_path.glob(".roll.png.*"))  # written atomically


def test_the_engine_never_imports_qt_pyqtgraph_or_vispy():
    script = textwrap.dedent("""
        import sys
        import lsys_studio, lsys_studio.lang.loader, lsys_studio.cli
        import lsys_studio.interpret.lsystem_music, lsys_studio.playback.conductor, lsys_studio.devices.midi_ports
        import lsys_studio.develop.cells, lsys_studio.lang.cell_parser, lsys_studio.export.musicxml
        lsys_studio.cli.build_parser()
        bad = sorted(m for m in sys.modules if m.split('.')[0] in ('PySide6', 'pyqtgraph', 'vispy', 'ui'))
        print(bad)
        sys.exit(1 if bad else 0)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"the engine loaded GUI modules: {done.stdout} {done.stderr}"
