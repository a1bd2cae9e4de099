"""Without a MIDI system (here: a JACK server name nobody serves) the composer gets one message that says
what to do, without libjack's own lines about server sockets, and exit status 1."""

from __future__ import annotations

import os
import subprocess
import sys


def test_ports_without_a_jack_server_says_what_to_do():
    env = dict(os.environ, JACK_DEFAULT_SERVER="lsys-nobody-serves-this", LSYS_MIDI_API="jack",
               JACK_NO_START_SERVER="1")
    done = subprocess.run([sys.executable, "-m", "lsys_studio.cli", "ports"], env=env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "cannot reach the JACK MIDI system: no JACK server is running: start one" in lines[0]
    assert "LSYS_MIDI_API=alsa" in lines[0] and "Traceback" not in done.stderr
