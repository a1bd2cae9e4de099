"""Real MIDI through a real JACK server (dummy driver): python-rtmidi's JACK API, JACK-Client, mido."""

from __future__ import annotations

import queue
import subprocess
import time

import jack
import mido
import pytest
import rtmidi

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime

NOTE_ON = [0x90, 60, 100]  # channel 1, middle C, velocity 100


def _wait_for(get, timeout: float = 2.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        item = get()
        if item:
            return item
        time.sleep(0.001)
    return None


def jack_connect(source: str, destination: str) -> None:
    """Connect two JACK ports with the `jack_connect` program (as a user's patchbay would)."""
    subprocess.run(["jack_connect", source, destination], check=True, timeout=10)


def test_jack_server_runs_with_the_requested_rate_and_period(jack_server):
    client = jack.Client("lsys-infra-probe", no_start_server=True, servername=jack_server.name)
    try:
        assert client.samplerate == jack_server.sample_rate == 48000
        assert client.blocksize == jack_server.period == 64
    finally:
        client.close()


def test_python_rtmidi_wheel_has_the_jack_api():
    assert rtmidi.API_UNIX_JACK in rtmidi.get_compiled_api()


def test_note_on_from_rtmidi_output_arrives_at_a_jack_client_input_port(jack_server):
    received: queue.SimpleQueue[tuple[int, bytes]] = queue.SimpleQueue()
    client = jack.Client("lsys-infra-sink", no_start_server=True)  # finds the server via JACK_DEFAULT_SERVER
    inport = client.midi_inports.register("in")

    @client.set_process_callback
    def process(frames: int) -> None:
        for offset, data in inport.incoming_midi_events():
            received.put((offset, bytes(data)))

    out = rtmidi.MidiOut(rtmidi.API_UNIX_JACK, name="lsys-infra-src")
    try:
        out.open_virtual_port("out")
        with client:  # activate
            client.connect("lsys-infra-src:out", inport.name)
            out.send_message(NOTE_ON)
            event = _wait_for(lambda: None if received.empty() else received.get())
    finally:
        out.close_port()
        client.close()
    assert event is not None, "note-on never reached the JACK input port"
    offset, data = event
    assert data == bytes(NOTE_ON)
    assert 0 <= offset < jack_server.period


def test_rtmidi_to_rtmidi_over_jack_including_timing_messages(jack_server):
    out = rtmidi.MidiOut(rtmidi.API_UNIX_JACK, name="lsys-infra-a")
    inp = rtmidi.MidiIn(rtmidi.API_UNIX_JACK, name="lsys-infra-b")
    inp.ignore_types(sysex=False, timing=False)  # else MTC quarter-frames (0xF1) are silently dropped
    try:
        out.open_virtual_port("out")
        inp.open_virtual_port("in")
        jack_connect("lsys-infra-a:out", "lsys-infra-b:in")
        out.send_message([0xF1, 0x23])  # MTC quarter-frame
        out.send_message(NOTE_ON)
        first = _wait_for(inp.get_message)
        second = _wait_for(inp.get_message)
    finally:
        out.close_port()
        inp.close_port()
    assert first is not None and first[0] == [0xF1, 0x23]
    assert second is not None and second[0] == NOTE_ON


def test_mido_with_the_rtmidi_jack_backend_sends_and_receives(jack_server):
    backend = mido.Backend("mido.backends.rtmidi/UNIX_JACK")
    with (
        backend.open_input("lsys-infra-mido-in", virtual=True, client_name="lsys-infra-mido-in") as port_in,
        backend.open_output(
            "lsys-infra-mido-out", virtual=True, client_name="lsys-infra-mido-out"
        ) as port_out,
    ):
        jack_connect("lsys-infra-mido-out:lsys-infra-mido-out", "lsys-infra-mido-in:lsys-infra-mido-in")
        port_out.send(mido.Message("note_on", channel=0, note=64, velocity=90))
        msg = _wait_for(port_in.poll)
    assert msg is not None and (msg.type, msg.note, msg.velocity) == ("note_on", 64, 90)
