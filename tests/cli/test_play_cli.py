"""``lsys-studio ports`` and ``lsys-studio play`` on a real JACK server, run as the user runs them: a
separate process, ended by the piece, by the timecode source, or by SIGTERM (every note silenced)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from lsys_studio.cli import main
from lsys_studio.cli.play import parse_duration, split_offset

#: real-time: run alone, after the parallel part of `make test`.
pytestmark = pytest.mark.realtime


def lsys_studio(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "lsys_studio.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ))


def wait_for(proc: subprocess.Popen, text: str, timeout: float = 30) -> str:
    """Read the process's stderr until a line contains ``text``; the lines read."""
    lines = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return "".join(lines)
    raise AssertionError(f"{text!r} never came; stderr so far:\n{''.join(lines)}")


def test_ports_lists_outputs_and_inputs_as_play_accepts_them(jack_server, jack_peers, capsys):
    with jack_peers.peer("receive", "cli-ports"):
        assert main(["ports"]) == 0
    out = capsys.readouterr().out
    assert "MIDI outputs (play --port, --mtc-out, --clock-out) on JACK:\n" in out
    assert "  cli-ports:in\n" in out and "MIDI inputs (play --sync-in) on JACK:" in out


def test_play_returns_when_the_piece_has_ended_having_played_the_render(live, jack_peers, jack_retry):
    path = live.GRAMMARS / "default.lsys"  # (11.2): 17 quarter notes, 8.5 s
    reference = live.offline(path)

    def run():
        with jack_peers.peer("receive", "cli-play") as recv:
            began = time.monotonic()
            proc = lsys_studio("play", str(path), "--port", "cli-pl")  # a unique part of the name
            out, err = proc.communicate(timeout=60)
            took = time.monotonic() - began
            return proc.returncode, out, err, took, live.received(jack_peers.finish(recv))

    def check(result, missed):
        code, out, err, took, got = result
        if code != 0:
            return f"exit {code}: {err}"
        if [m.note for _, m in live.note_ons(got)] != [n.pitch for n in reference.notes()]:
            return "the notes are not the render's"
        if live.sounding(m for _, m in got):
            return "notes left sounding"
        if not 8.5 < took < 20:
            return f"took {took:.1f} s"
        return None

    code, out, err, took, got = jack_retry(run, check)
    assert "play: " in err and "into cli-play:in (JACK)" in err
    assert out.strip() == "played 17 notes, to 00:00:08:12"


def test_sigterm_stops_cleanly_silencing_every_note(live, jack_server, jack_peers, tmp_path):
    chords = tmp_path / "chords.lsys"
    chords.write_text("set bpm = 30; set steps = 0;\naxiom: WN (C E G) (D F A);\n")  # 8 s of held chords
    with jack_peers.peer("receive", "cli-term") as recv:
        proc = lsys_studio("play", str(chords), "--port", "cli-term:in")
        wait_for(proc, "play: ")
        time.sleep(1.5)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
        got = live.received(jack_peers.finish(recv))
    assert proc.returncode == 130, err
    assert "play: stopped; all notes off" in err
    assert [m.note for _, m in live.note_ons(got)] == [60, 64, 67]
    assert live.sounding(m for _, m in got) == 0
    assert any(m.type == "control_change" and m.control == 123 for _, m in got)


def test_play_chasing_mtc_runs_until_the_piece_has_ended(live, jack_peers, jack_retry, tmp_path):
    piece = tmp_path / "short.lsys"
    piece.write_text("set bpm = 240; set steps = 2;\naxiom: C D E;\nC -> D; D -> E; E -> F;\n")  # 9 notes, 2.25 s
    reference = live.offline(piece)
    plan = [{"tc": "00:59:59:00", "rate": "25", "seconds": 5.0}]

    def run():
        with jack_peers.peer("receive", "cli-chase") as recv, jack_peers.peer("daw", "cli-daw", json.dumps(plan)) as daw:
            proc = lsys_studio("play", str(piece), "--port", "cli-chase:in", "--sync", "mtc", "--sync-in", "cli-daw",
                               "--start", "01:00:00:00")
            waiting = wait_for(proc, "waiting for MTC")
            daw.stdin.write("go\n")
            daw.stdin.flush()
            out, err = proc.communicate(timeout=30)
            ended = time.monotonic_ns()
            report = json.loads(daw.stdout.readline())  # once the DAW has sent all its timecode
            return proc.returncode, out, waiting + err, report, ended, live.received(jack_peers.finish(recv))

    def check(result, missed):
        code, out, err, report, ended, got = result
        if code != 0:
            return f"exit {code}: {err}"
        if [m.note for _, m in live.note_ons(got)] != [n.pitch for n in reference.notes()]:
            return "the notes are not the render's"
        timeline = jack_peers.Timeline(report["sent"], "00:59:59:00", "25")
        first = live.note_ons(got)[0][0]
        if abs(timeline.seconds(first) - 3600) > 0.003 + 0.004 * bool(missed):
            return f"the first note came at {timeline.seconds(first) - 3600:+.4f} s from 01:00:00:00"
        if ended > report["sent"][-1][0]:
            return "it went on after the piece had ended"
        return None

    code, out, err, *_ = jack_retry(run, check)
    assert "waiting for MTC from cli-daw:mtc" in err and "the piece begins at 01:00:00:00" in err
    assert "locked at" in err and out.startswith("played 9 notes")


def test_files_with_offsets_play_together_and_a_duration_stops_early(live, jack_server, jack_peers, realtime,
                                                                    tmp_path):
    a = tmp_path / "a.lsys"
    a.write_text("set bpm = 240; set steps = 0;\naxiom: C C C C C C C C;\n")  # 0, 0.25, ... 1.75 s
    b = tmp_path / "b.lsys"
    b.write_text("set bpm = 240; set steps = 0;\naxiom: G G G G;\n")
    want = [(0.0, 60), (0.25, 60), (0.5, 60), (0.6, 67), (0.75, 60), (0.85, 67), (1.0, 60), (1.1, 67),
            (1.25, 60), (1.35, 67)]  # b 15 frames (0.6 s) in; --duration 1.5 stops both before 1.5 s

    def run():
        with jack_peers.peer("receive", "cli-both") as recv:
            proc = lsys_studio("play", str(a), f"{b}@00:00:00:15", "--port", "cli-both:in", "--duration", "1.5")
            out, err = proc.communicate(timeout=30)
            return proc.returncode, out, err, live.note_ons(live.received(jack_peers.finish(recv)))

    def content(result, missed):
        code, out, err, got = result
        if code != 0:
            return f"exit {code}: {err}"
        if not out.startswith("played 10 notes"):
            return f"the player reports {out!r}"  # what was sent, whatever JACK delivered
        if missed == 0 and [m.note for _, m in got] != [n for _, n in want]:
            return f"heard {[m.note for _, m in got]}"
        return None

    def timing(result):
        got = result[3]
        t0 = got[0][0]
        late = max(abs((t - t0) / 1e9 - at) for (t, _), (at, _) in zip(got, want, strict=True))
        return None if late <= 0.012 else f"a note {late * 1000:.1f} ms off its place"

    realtime.judge(run, content, timing)


@pytest.mark.parametrize("args,message", [
    (["--port", "nowhere"], "--port no MIDI output port matches 'nowhere'"),
    (["--sync-in", "x"], "--sync-in needs --sync mtc or --sync clock"),
    (["--sync", "mtc", "--mtc-out", "x"], "--mtc-out runs on the internal clock"),
    (["--start", "25:00:00:00"], "timecode 25:00:00:00.00 is out of range at 25 fps"),
    (["--duration", "soon"], "--duration 'soon': give seconds"),
    (["--fps", "31"], "unknown frame rate '31'"),
])
def test_bad_options_say_what_is_wrong(live, jack_server, args, message, capsys):
    assert main(["play", str(live.GRAMMARS / "default.lsys"), *args]) == 2
    assert message in capsys.readouterr().err


def test_a_missing_file_is_a_usage_error(capsys):
    assert main(["play", "no/such/piece.lsys"]) == 2
    assert "no such file: no/such/piece.lsys" in capsys.readouterr().err


def test_durations_and_offsets_are_read_as_written(tmp_path):
    assert parse_duration("90") == 90 and parse_duration("1:30") == 90 and parse_duration("00:01:30:00") == 90
    assert split_offset("piece.lsys@00:00:04:00") == ("piece.lsys", "00:00:04:00")
    assert split_offset("piece.lsys@2.5") == ("piece.lsys", "2.5")
    odd = tmp_path / "a@1"
    odd.write_text("")
    assert split_offset(str(odd)) == (str(odd), None)  # an existing file is taken as it is named
