"""``ports`` and ``play``: list the MIDI ports, and play programs live through the Conductor.

``lsys-studio ports`` prints the outputs and inputs as ``play`` accepts them (for JACK ``client:port``).

``lsys-studio play FILE [FILE@OFFSET ...] [--port NAME] [--sync internal|mtc|clock|link|free] [--link] [--sync-in PORT]
[--mtc-out PORT --fps 25] [--clock-out PORT] [--start SMPTE] [--duration D]`` with render's development
options (``--steps``, ``--beats``, ``--seed``, ``--interpret``, ``--max-modules``). Several files play
together, each from its own offset (``piece.lsys@00:00:04:00``, SMPTE, thesis 9.6.2). ``--start`` is the
timecode at which the piece begins. Without a sync source play starts at once and returns when the piece
has ended; chasing MTC or MIDI clock it runs until the piece has ended or it is interrupted. Ctrl-C and
SIGTERM stop cleanly: every sounding note is silenced. A port NAME may be any part of a listed name that
matches only one port; without ``--port`` the built-in synthesiser plays (``--soundfont``, ``--audio``), and
``--virtual`` opens LSys Studio's own virtual output for others to connect to.
"""

from __future__ import annotations

import os
import re
import signal
import sys
import threading
import time
from fractions import Fraction

from lsys_studio.cli import plural
from lsys_studio.cli.render import foresee_growth
from lsys_studio.devices.jack_output import open_midi_output  # frame-accurate on JACK, rtmidi on ALSA
from lsys_studio.devices.link_session import open_link
from lsys_studio.devices.midi_ports import (
    MidiInput,
    MidiPortError,
    list_ports,
    midi_api_name,
    resolve_port,
)
from lsys_studio.errors import UsageError
from lsys_studio.interpret.select import development_for
from lsys_studio.lang.loader import load
from lsys_studio.lang.lsystem_model import INTERPRET_MODES
from lsys_studio.music.events import Note
from lsys_studio.music.live import LiveInputs
from lsys_studio.playback.conductor import SYNC_SOURCES, Conductor
from lsys_studio.playback.tevents import TDevelopment, TSynchro, as_offset
from lsys_studio.timing.smpte import FrameRate
from lsys_studio.timing.tempo import TimingError

__all__ = ["register", "parse_duration", "split_offset"]

_OFFSET = re.compile(r"^(?P<file>.+)@(?P<offset>\d{1,2}[:;]\d{1,2}[:;]\d{1,2}[:;]\d{1,2}(?:\.\d{1,2})?|\d+(?:\.\d+)?)$")


def parse_duration(text: str) -> Fraction:
    """Seconds of ``--duration``: ``90``, ``1:30`` (minutes:seconds) or an SMPTE ``00:01:30:00``."""
    value = text.strip()
    try:
        if value.count(":") + value.count(";") >= 3:
            seconds = as_offset(value)
        elif ":" in value:
            minutes, sec = value.split(":")
            seconds = int(minutes) * 60 + Fraction(sec)
        else:
            seconds = Fraction(value)
    except (TimingError, ValueError, ZeroDivisionError):
        raise UsageError(f"--duration {text!r}: give seconds (90), minutes:seconds (1:30) or SMPTE "
                         "(00:01:30:00)") from None
    if seconds <= 0:
        raise UsageError(f"--duration must be positive, not {text!r}")
    return seconds


def split_offset(argument: str) -> tuple[str, str | None]:
    """``FILE@OFFSET`` -> (FILE, OFFSET); a plain FILE (even one with an '@' in its name) -> (FILE, None)."""
    match = _OFFSET.match(argument)
    if match is None or os.path.exists(argument):
        return argument, None
    return match["file"], match["offset"]


def _ports(direction: str) -> list[str]:
    return list_ports(direction)  # type: ignore[arg-type]


def _resolve(name: str, direction: str, option: str) -> str:
    try:
        return resolve_port(name, _ports(direction), direction)  # type: ignore[arg-type]
    except MidiPortError as exc:
        raise UsageError(f"{option} {exc}") from None


def cmd_ports(args) -> int:
    api = midi_api_name()
    for direction, what in (("output", "outputs (play --port, --mtc-out, --clock-out)"),
                            ("input", "inputs (play --sync-in)")):
        ports = _ports(direction)
        print(f"MIDI {what} on {api}:")
        print("\n".join(f"  {p}" for p in ports) if ports else "  (none)")
    return 0


def _developments(args):
    """The TEvent to play: one development, or several together each at its own offset."""
    parts = []
    args.live = None
    for argument in args.files:
        path, offset = split_offset(argument)
        if not os.path.exists(path):
            raise UsageError(f"no such file: {path}")
        model = load(path)
        live = None
        if model.live and args.live is None:  # the first program binding live names listens to the input
            live = args.live = LiveInputs(model.live)
        dev = development_for(model, steps=args.steps, beats=args.beats, seed=args.seed,
                              interpret=args.interpret, size_limit=args.max_modules, live=live)
        foresee_growth(model, dev, args.max_modules)
        parts.append(TDevelopment(dev, offset, name=os.path.splitext(os.path.basename(path))[0]))
    return parts[0] if len(parts) == 1 and parts[0].offset_s == 0 else TSynchro(parts)


class _Reporter:
    """State changes and warnings on stderr; counts the notes played."""

    def __init__(self, conductor) -> None:
        self.conductor = conductor
        self.notes = 0
        self.ended = threading.Event()

    def notify(self, kind: str, payload) -> None:
        if kind == "events":
            self.notes += sum(isinstance(e, Note) for e in payload)
        elif kind == "state":
            where = self.conductor.timecode().format(subframes=False)
            print(f"play: {payload} at {where}", file=sys.stderr, flush=True)
        elif kind in ("warning", "error"):
            print(f"play: {kind}: {payload}", file=sys.stderr, flush=True)
        elif kind == "end":
            self.ended.set()


def cmd_play(args) -> int:
    if args.steps is not None and args.steps < 0:
        raise UsageError("-n/--steps must be 0 or more")
    duration = parse_duration(args.duration) if args.duration else None
    rate = FrameRate.parse(args.fps)
    start = as_offset(args.start, rate)  # a bad timecode is refused before any port is opened
    chasing = args.sync in ("mtc", "clock")
    if args.sync_in and not chasing:
        raise UsageError("--sync-in needs --sync mtc or --sync clock")
    if args.mtc_out and args.sync != "internal":
        raise UsageError(f"--mtc-out runs on the internal clock: it cannot be used with --sync {args.sync}")
    if args.link and args.sync != "internal":
        raise UsageError(f"--link leads the Link session on the internal clock: it cannot be used with --sync {args.sync}")
    if args.clock_out and args.sync in ("clock", "free"):
        raise UsageError(f"--clock-out cannot be used with --sync {args.sync}")
    sync_in = _resolve(args.sync_in, "input", "--sync-in") if args.sync_in else None
    port = _resolve(args.port, "output", "--port") if args.port else None
    mtc_port = _resolve(args.mtc_out, "output", "--mtc-out") if args.mtc_out else None
    clock_port = _resolve(args.clock_out, "output", "--clock-out") if args.clock_out else None
    root = _developments(args)
    outputs = []
    try:
        try:
            if port or args.virtual:
                out, api = (open_midi_output(port) if port else open_midi_output(virtual=True)), midi_api_name()
            else:
                out = _synth(args)
                api = f"{out.backend}, {out.soundfont.name}"
            outputs.append(out)
            mtc = clock = None
            if mtc_port:
                mtc = out if mtc_port == port else open_midi_output(mtc_port)
                outputs.append(mtc)
            if clock_port:
                clock = out if clock_port == port else (mtc if clock_port == mtc_port else open_midi_output(clock_port))
                outputs.append(clock)
        except MidiPortError as exc:
            raise UsageError(str(exc)) from None
        try:  # Link: followed with --sync link, led (its tempo, start and stop) with --link
            session = open_link() if args.sync == "link" or args.link else None
        except MidiPortError as exc:
            raise UsageError(str(exc)) from None
        if session is not None:
            outputs.append(_LinkLeave(session))
        conductor = Conductor(root, output=out, start_timecode=start, mtc_rate=rate, mtc_out=mtc,
                              clock_out=clock, midi_input=MidiInput, link=session, live=args.live)
        return _play(conductor, args, duration, sync_in, out, api)
    finally:
        for o in dict.fromkeys(outputs):
            o.close()


class _LinkLeave:
    """Leaves the Link session when play ends (closed with the outputs)."""

    def __init__(self, session) -> None:
        self.session = session

    def close(self) -> None:
        self.session.enabled = False


def _synth(args):
    """The built-in synthesiser (``play`` without ``--port``); its problems say how to fix them."""
    # lazy: importing the synth loads libfluidsynth (an optional C library); only play without --port needs it
    from lsys_studio.devices.synth import BuiltinSynth, SynthError

    try:
        return BuiltinSynth(args.soundfont, audio=args.audio)
    except SynthError as exc:
        raise UsageError(f"{exc} (or play into a MIDI port with --port NAME)") from None


def _play(conductor, args, duration, sync_in, out, api: str) -> int:
    reporter = _Reporter(conductor)
    conductor.add_observer(reporter)
    previous = signal.getsignal(signal.SIGTERM)

    def terminate(_signum, _frame):
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, terminate)
    try:
        if duration is not None:
            conductor.set_range(0, duration, seconds=True)
        chasing = args.sync in ("mtc", "clock", "link")
        if chasing:
            conductor.prepare()  # index now, so a DAW's locate is answered at once
        conductor.set_sync(args.sync, sync_in)
        if conductor.live is not None:
            try:
                name = conductor.open_live(_resolve(args.live_in, "input", "--live-in") if args.live_in else None)
            except MidiPortError as exc:
                raise UsageError(str(exc)) from None
            print(f"play: live names {', '.join(conductor.live.bindings)} listen to {name}", file=sys.stderr,
                  flush=True)
        elif args.live_in or args.take:
            raise UsageError("--live-in and --take need a program that binds live names ('live x = cc(1);')")
        conductor.play()
        where = f"into {out.name} ({api})"
        if args.sync == "link":
            print(f"play: waiting for the Ableton Link session to play; playing {where} from its next bar",
                  file=sys.stderr, flush=True)
        elif chasing:
            source = sync_in or f"{api} input '{conductor.links.VIRTUAL_INPUT}'"
            print(f"play: waiting for {args.sync.upper()} from {source}; playing {where}; the piece begins at "
                  f"{conductor.timecode(0).format(subframes=False)}", file=sys.stderr, flush=True)
        else:
            print(f"play: {', '.join(args.files)} {where}", file=sys.stderr, flush=True)
        while not reporter.ended.wait(0.2):
            if not chasing and conductor.wait(0):
                break
        conductor.drained(timeout=30)
        time.sleep(0.05)  # the last note-offs are on the wire
        print(f"played {plural(reporter.notes, 'note')}, to {conductor.timecode().format(subframes=False)}", flush=True)
        return 0
    except KeyboardInterrupt:
        print("play: stopped; all notes off", file=sys.stderr, flush=True)
        raise
    finally:
        if args.take and conductor.live is not None:
            end = conductor.save_take(args.take)
            print(f"play: the take (to beat {end:g}) is in {args.take}; 'lsys-studio render --take' plays it again",
                  file=sys.stderr, flush=True)
        conductor.close()
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous)


def register(sub) -> None:
    p = sub.add_parser("ports", help="list the MIDI ports to play into and to sync from",
                       description="List MIDI outputs and inputs, named as play's options accept them.")
    p.set_defaults(func=cmd_ports)

    p = sub.add_parser("play", help="play programs live on the built-in synthesiser or into a MIDI port, optionally synced to MTC or MIDI clock",
                       description="Develop FILE and play it in real time. Several files play together; "
                                   "FILE@OFFSET starts one later (SMPTE hh:mm:ss:ff, or seconds).")
    p.add_argument("files", nargs="+", metavar="FILE[@OFFSET]",
                   help=".lsys or .cell programs, each optionally @ an offset (SMPTE or seconds)")
    p.add_argument("--port", metavar="NAME", help="MIDI output (as 'lsys-studio ports' lists it, or a unique "
                   "part of it); default: the built-in synthesiser")
    p.add_argument("--virtual", action="store_true",
                   help="play into LSys Studio's own virtual MIDI output (for a DAW to connect to) instead")
    p.add_argument("--soundfont", metavar="FILE", help="the built-in synthesiser's SoundFont (.sf2/.sf3); default: "
                   "$LSYS_SOUNDFONT, else the first GM soundfont in ~/.local/share/sounds/sf2 or /usr/share/sounds/sf2")
    p.add_argument("--audio", choices=("auto", "jack", "pulseaudio", "pipewire", "alsa"), default=None,
                   help="where the built-in synthesiser plays: JACK when a server runs, else PulseAudio/PipeWire, "
                        "else ALSA (auto, the default; $LSYS_AUDIO)")
    p.add_argument("--sync", choices=SYNC_SOURCES, default="internal",
                   help="internal clock (default), chase MTC, follow MIDI clock, follow the Ableton Link session "
                        "(tempo, beat phase, start/stop; from its next bar), or free run (as fast as possible)")
    p.add_argument("--link", action="store_true", help="lead the Ableton Link session on the internal clock: "
                   "its tempo, start and stop follow the piece")
    p.add_argument("--sync-in", metavar="PORT", help="MIDI input to chase (default: a virtual input "
                   "'LSys Studio sync in')")
    p.add_argument("--live-in", metavar="PORT", help="MIDI input the program's live names listen to (default: "
                   "a virtual input 'LSys Studio live')")
    p.add_argument("--take", metavar="TAKE.json", help="record what arrives on the live input to TAKE.json "
                   "(render --take plays it again)")
    p.add_argument("--mtc-out", metavar="PORT", help="send MIDI Time Code to PORT (a DAW can follow)")
    p.add_argument("--fps", default="25", help="MTC frame rate: 24, 25, 29.97df, 29.97 or 30 (default 25)")
    p.add_argument("--clock-out", metavar="PORT", help="send MIDI clock (24 per quarter note) to PORT")
    p.add_argument("--start", metavar="SMPTE", default=None,
                   help="timecode at which the piece begins (default 00:00:00:00)")
    p.add_argument("--duration", metavar="D", help="play only D: seconds, minutes:seconds or SMPTE")
    p.add_argument("-n", "--steps", type=int, metavar="N", help="play derivation steps 0..N (default: the "
                   "file's 'set steps', else 1)")
    p.add_argument("--beats", type=float, metavar="B", help="stop the development after B beats")
    p.add_argument("--seed", type=int, metavar="S", help="random seed (overrides the file's 'seed')")
    p.add_argument("--interpret", choices=INTERPRET_MODES, help="play every derivation word (all) or the last")
    p.add_argument("--max-modules", type=int, metavar="N", help="word size limit in modules (default 10,000,000)")
    p.set_defaults(func=cmd_play)
