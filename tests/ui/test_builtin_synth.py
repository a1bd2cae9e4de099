"""The studio plays through the built-in synthesiser: "Built-in synth" is in the Output list and is the default;
two bars of the example played from the window are heard on its JACK audio ports, recorded by a separate JACK
process (tests/support/audio_peer.py); the players' pan and volume reach it; muting every player leaves it
silent; a missing SoundFont is said with its fix and the studio goes on working."""

from __future__ import annotations

import time

import numpy as np
import pytest
from support import audio_peer

from ui.conductor_panel import SYNTH_LABEL, SYNTH_OUTPUT
from ui.engine_bridge import ChannelMix

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime


def synth_window(make_window, gui, qtbot, tmp_path):
    from ui.settings import Settings

    config = tmp_path / "synthcfg"
    assert Settings(config / "settings.ini").output_port == SYNTH_OUTPUT  # a new user's default
    window = make_window(gui.example_piece(), settings_dir=config, output=SYNTH_OUTPUT)
    qtbot.waitUntil(lambda: window.bridge.output_name == SYNTH_LABEL, timeout=15_000)
    return window


def test_two_bars_through_the_builtin_synth_are_heard_on_its_ports(make_window, gui, qtbot, tmp_path):
    window = synth_window(make_window, gui, qtbot, tmp_path)
    box = window.conductor.output_box
    assert box.itemData(0) == SYNTH_OUTPUT and box.itemText(0) == SYNTH_LABEL
    assert box.currentData() == SYNTH_OUTPUT
    synth = window.bridge.output
    assert synth.backend == "jack" and synth.ports
    end = 8.0
    with audio_peer.recorder(synth.ports, tmp_path, name="lsys-gui-synth-rec") as rec:
        window.bridge.set_range(0.0, end)
        window.bridge.locate(0.0)
        window.bridge.play()
        qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
        qtbot.waitUntil(lambda: window.bridge.state == "stopped", timeout=30_000)
        qtbot.wait(300)
        # every player panned hard left at half volume: the synth's channels say so and the left is louder
        channels = dict(window.bridge.mixer.channels)
        for player in channels:
            window.bridge.set_mix(player, ChannelMix(volume=0.5, pan=-1.0))
        window.bridge.locate(0.0)
        window.bridge.play()
        qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
        panned_from = time.monotonic_ns()
        qtbot.wait(1500)
        panned_to = time.monotonic_ns()
        window.bridge.stop()
        qtbot.wait(300)
        for channel in channels.values():
            assert synth._synth.get_cc(channel - 1, 10) == 0
            assert synth._synth.get_cc(channel - 1, 7) <= 64
        # every player muted: nothing more is heard
        for player in window.bridge.mixer.channels:
            window.bridge.set_mix(player, ChannelMix(mute=True))
        window.bridge.locate(0.0)
        window.bridge.play()
        qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
        qtbot.wait(1500)
        muted_from = time.monotonic_ns()
        qtbot.wait(800)
        window.bridge.stop()
        qtbot.wait(300)
    a, b = rec.result.frame_of_ns(panned_from + 300_000_000), rec.result.frame_of_ns(panned_to)
    left, right = (float(np.sqrt(np.mean(rec.result.audio[a:b, i] ** 2))) for i in (0, 1))
    assert left > 0.003 and left > 2 * right, f"panned left: left RMS {left:.4f}, right {right:.4f}"
    audio = rec.result.mono()
    level = float(np.sqrt(np.mean(audio[: rec.result.frame_of_ns(panned_from)] ** 2)))
    assert level > 0.003, f"two bars through the built-in synth were silent (RMS {level:.5f})"
    assert rec.result.rms_after(muted_from, 0.6) < 1e-3, "muted players were still heard"


def test_a_missing_soundfont_is_said_with_its_fix_and_the_studio_works_on(make_window, gui, qtbot, tmp_path,
                                                                         monkeypatch):
    monkeypatch.setenv("LSYS_SOUNDFONT", str(tmp_path / "gone.sf2"))
    window = make_window(gui.grammars / "default.lsys", output=SYNTH_OUTPUT)
    qtbot.waitUntil(lambda: window.bridge.synth_problem is not None, timeout=15_000)
    gui.wait_settled(window)
    rows = [r for r in window.messages.rows() if r[0] in ("warning", "error")]
    assert len(rows) == 1 and "fluid-soundfont-gm" in rows[0][2] and "Soundfont" in rows[0][2], rows
    assert window.bridge.output is None
    window.bridge.play()  # silent, but the transport runs
    qtbot.waitUntil(lambda: window.bridge.state == "playing", timeout=5_000)
    window.bridge.stop()
    window.editor.setPlainText(window.document.text.replace("C -> E;", "C -> E G;"))  # still edits and develops
    gui.wait_settled(window)
    assert 67 in {n.pitch for n in window.bridge.performance.notes()}
    monkeypatch.delenv("LSYS_SOUNDFONT")
    window.set_soundfont("/usr/share/sounds/sf2/FluidR3_GM.sf2")  # Tools > Soundfont: now it plays
    qtbot.waitUntil(lambda: window.bridge.output_name == SYNTH_LABEL, timeout=15_000)
    assert window.bridge.output.soundfont.name == "FluidR3_GM.sf2"


def test_without_a_midi_system_the_builtin_synth_stands_in(make_window, gui, qtbot, monkeypatch):
    monkeypatch.setenv("LSYS_MIDI_API", "alsa")  # no ALSA sequencer here: no MIDI system; JACK audio runs
    window = make_window(gui.grammars / "default.lsys", output="")  # the user chose the virtual MIDI port
    qtbot.waitUntil(lambda: window.bridge.output_name == SYNTH_LABEL, timeout=15_000)
    gui.wait_settled(window)
    assert window.conductor.output_box.currentData() == SYNTH_OUTPUT
    assert window.settings.output_port == ""  # the choice is kept: that port opens when MIDI is back
    texts = [r[2] for r in window.messages.rows()]
    assert any("no MIDI output" in t for t in texts)
    assert any("built-in synth" in t and "while there is no MIDI output" in t for t in texts)
