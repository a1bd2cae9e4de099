"""``render``: play a program's development and write MIDI (and MusicXML, WAV) files.

``lsys-studio render FILE -o out.mid [--musicxml out.musicxml] [--wav out.wav] [--steps N] [--beats B]
[--seed S]`` prints what it wrote (players, notes, length in bars and in time); a long render shows its
progress on stderr. Every output replaces an existing file only once all of them are completely written
(one failing leaves every earlier file as it was); an output that is the program itself, or two outputs on
one path, is refused before any work. SIGTERM stops a render cleanly (exit 143, no partial file).
:func:`render_default` is what ``lsys-studio demo`` renders.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from lsys_studio.cli import plural
from lsys_studio.develop.discrete import CompiledLSystem
from lsys_studio.develop.engines import compile_model
from lsys_studio.develop.protocol import Development
from lsys_studio.errors import Diagnostic, UsageError
from lsys_studio.export.atomic import check_output_folder, check_paths, output_group
from lsys_studio.export.audio import MissingSynthesizerError, find_fluidsynth, find_soundfont, render_wav
from lsys_studio.export.midifile import resolve_overlaps, write_midi
from lsys_studio.export.musicxml import write_musicxml
from lsys_studio.interpret.cell_music import draws
from lsys_studio.interpret.lsystem_music import LSystemComposition, is_turtle_program
from lsys_studio.interpret.select import development_for
from lsys_studio.lang.cell_model import CellProgram
from lsys_studio.lang.loader import load
from lsys_studio.lang.lsystem_model import INTERPRET_MODES, LSystem, silenced_players
from lsys_studio.lang.program import Program
from lsys_studio.music import gm
from lsys_studio.music.events import Marker, TimeSignature
from lsys_studio.music.live import LiveInputs
from lsys_studio.music.meter import Meter
from lsys_studio.playback.conductor import Conductor
from lsys_studio.timing.tempo import TimingError

__all__ = ["register", "render_file", "render_default", "RenderSummary", "DEFAULT_COMPOSITION", "DEMO_PIECE"]

DEFAULT_COMPOSITION = Path(__file__).resolve().parents[2] / "grammars" / "default.lsys"
#: What ``make demo`` (``lsys-studio demo``) plays: the showcase sonata.
DEMO_PIECE = Path(__file__).resolve().parents[2] / "grammars" / "showcase" / "sonata.cell"


@dataclass
class RenderSummary:
    """What a render produced: the performance, the files written (kind, path) and the warnings."""

    performance: object
    written: list[tuple[str, str]] = field(default_factory=list)
    warnings: list[Diagnostic] = field(default_factory=list)
    played: str = ""  # which derivation words were played, e.g. "derivation steps 0..5 in turn"
    skipped: list[str] = field(default_factory=list)
    silence: str = ""  # why a program that plays no notes is silent

    @property
    def notes(self) -> int:
        """The notes a MIDI file of the piece holds (a unison a player plays twice at once is one note)."""
        return sum(self.counts().values())

    def counts(self) -> dict[str, int]:
        """Notes per player as a MIDI file holds them (:func:`~lsys_studio.export.midifile.resolve_overlaps`)."""
        by_player: dict[str, list] = {}
        for n in self.performance.notes():
            by_player.setdefault(n.player, []).append(n)
        return {name: len(resolve_overlaps(notes)) for name, notes in by_player.items()}

    def sections(self) -> list[tuple[str, str]]:
        """(bar number from 1, name) of each named section: "section" markers other than ``step k``."""
        sig = next(iter(self.performance.of_type(TimeSignature)), None)
        measure = sig.measure_beats if sig is not None else 4.0
        return [(_number(m.start_beats / measure + 1), m.text) for m in self.performance.of_type(Marker)
                if m.kind == "section" and not (m.text.startswith("step ") and m.text[5:].isdigit())]

    def bars(self) -> float:
        sigs = self.performance.of_type(TimeSignature)
        try:  # through every change of metre (a pickup bar counts as one)
            bar, offset, sig = Meter(sigs).locate(self.performance.end_beats)
            return bar + float(offset / sig.bar_length)
        except TimingError:  # a change off a barline: the first signature throughout
            measure = sigs[0].measure_beats if sigs else 4.0
            return self.performance.end_beats / measure

    def text(self) -> str:
        perf = self.performance
        counts = self.counts()

        lines = [f"wrote {path} ({kind})" for kind, path in self.written]
        lines += [f"skipped {what}" for what in self.skipped]
        players = perf.players or tuple(perf.player_info(n) for n in perf.player_names())
        parts = []
        for p in players:
            timbre = "drums" if p.is_drums else gm.program_name(p.program)
            parts.append(f"{p.name} ({plural(counts.get(p.name, 0), 'note')}, channel {p.channel}, {timbre})")
        lines.append(f"{plural(len(players), 'player')}: {', '.join(parts)}")
        seconds = perf.end_seconds
        bars, beats = _number(self.bars()), _number(perf.end_beats)
        lines.append(plural(self.notes, "note") + (f" from {self.played}" if self.played else "")
                     + f"; {bars} bar{'s' * (bars != '1')}, {_clock(seconds)} ({beats} beat{'s' * (beats != '1')})")
        sections = self.sections()
        if sections:
            lines.append("sections: " + ", ".join(f"{name} (bar {bar})" for bar, name in sections))
        if not self.notes:
            lines.append(f"no sound: {self.silence or 'nothing in this program plays a note'}")
        return "\n".join(lines)


def _number(x: float) -> str:
    return f"{x:.0f}" if abs(x - round(x)) < 1e-9 else f"{x:.2f}"


def _clock(seconds: float) -> str:
    m, s = divmod(seconds, 60.0)
    return f"{int(m)}:{s:06.3f}" if not float(s).is_integer() else f"{int(m)}:{int(s):02d}"


class _Progress:
    """Progress lines on stderr, only once a render has taken more than ``after`` seconds."""

    def __init__(self, stream=None, after: float = 1.0, every: float = 0.5):
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.monotonic()
        self.after, self.every, self.last = after, every, 0.0
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.shown = False

    def __call__(self, message: str, force: bool = False) -> None:
        now = time.monotonic()
        if now - self.t0 < self.after or (not force and now - self.last < self.every):
            return
        self.last = now
        self.shown = True
        if self.tty:
            self.stream.write(f"\r\x1b[K{message}")
        else:
            self.stream.write(message + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.shown and self.tty:
            self.stream.write("\r\x1b[K")
            self.stream.flush()


def _played(dev: Development) -> str:
    if not isinstance(dev, LSystemComposition):  # developments in continuous time have no derivation steps
        return ""
    last = dev.steps_played - 1
    if dev.interpret == "final":
        return f"the word of derivation step {dev.steps}"
    return f"derivation step{'s 0..' if last > 0 else ' '}{max(last, 0)} in turn"


def foresee_growth(model: Program, dev: Development, size_limit: int | None) -> None:
    """Refuse at once a piece whose word would outgrow the size limit on the way to its last step, where
    the engine foresees sizes (D0L), instead of playing every step up to the failing one first."""
    if not isinstance(model, LSystem) or not isinstance(dev, LSystemComposition) or dev.limit_beats is not None:
        return  # a piece cut at a beat may end before the step that grows too much
    for name in dict.fromkeys(p.system for p in model.players) or (None,):
        compiled = compile_model(model.system(name), size_limit)
        if isinstance(compiled, CompiledLSystem):  # the core rewriter knows its sizes ahead
            compiled.check_growth(dev.steps)


def render_file(source, *, midi: str | None = None, musicxml: str | None = None, wav: str | None = None,
                steps: int | None = None, beats: float | None = None, seed: int | None = None,
                interpret: str | None = None, size_limit: int | None = None, progress=None,
                take: str | os.PathLike | None = None) -> RenderSummary:
    """Load ``source`` (a path, program text or a model), develop it, write the requested files. ``take``: a
    take file of a live performance (``play --take``): the program's live names read what arrived in it, and
    the piece stops where the take ended (unless ``beats`` says otherwise), so the render is what was heard."""
    program = os.fspath(source) if isinstance(source, (str, os.PathLike)) and os.path.exists(source) else None
    check_paths([program, take and os.fspath(take)], [(midi, "MIDI file"), (musicxml, "MusicXML file"),
                                                      (wav, "WAV file")])
    if beats is not None and not (math.isfinite(beats) and beats > 0):
        raise UsageError(f"--beats must be a positive number, not {beats:g}")
    model = load(source) if isinstance(source, (str, os.PathLike)) else source
    say = progress or (lambda message, force=False: None)
    live = None
    if take is not None:
        live, take_end = LiveInputs.from_take_file(take, getattr(model, "live", ()))
        if beats is None:
            beats = take_end
    dev = development_for(model, steps=steps, beats=beats, seed=seed, interpret=interpret, size_limit=size_limit,
                          live=live)
    foresee_growth(model, dev, size_limit)
    def on_chunk(now: float, end: float | None) -> None:
        say(f"render: {_number(now)} of {_number(end or now)} beats")

    if isinstance(dev, LSystemComposition):
        total = dev.steps
        dev.on_step = lambda k: say(f"render: derivation step {k} of {total}")
    perf = Conductor(dev, snapshots=False).render(progress=on_chunk)  # the playback path, free-running
    # muted (or not soloed) players are left out of every file: the render is what the composer hears
    perf = perf.without_players(silenced_players(getattr(model, "players", ())))
    summary = RenderSummary(perf, warnings=list(dev.warnings), played=_played(dev),
                            silence=_silence(model, dev))
    with output_group():  # all the files, or none of them
        for kind, path, write in (("MIDI", midi, write_midi), ("MusicXML", musicxml, write_musicxml),
                                  ("WAV", wav, render_wav)):
            if path:
                say(f"render: writing {path}" + (" (FluidSynth)" if kind == "WAV" else ""), True)
                write(perf, path)
                summary.written.append((kind, os.fspath(path)))
    return summary


def _silence(model: Program, dev: Development) -> str:
    """Why a program would make no sound (said only when it plays no notes)."""
    if isinstance(model, CellProgram):
        if draws(model):
            return ("this program draws: its geom lists are turtle commands (F and f move the turtle, they are "
                    "not notes); see it in the studio's 3D view")
        return "its cells play no note (N, '.' or a note name like C4 in a geom list)"
    if (isinstance(dev, LSystemComposition) and dev.turtle) or (isinstance(model, LSystem) and is_turtle_program(model)):
        return ("a turtle program (it sets the turtle's angle or length): F and f draw, they are not notes; see "
                "it with 'lsys-studio geometry', hear its shape with 'lsys-studio sonify'")
    return "nothing in this program plays a note"


def render_default(out_dir: str | os.PathLike, piece: str | os.PathLike = DEMO_PIECE) -> RenderSummary:
    """Render ``piece`` (the showcase sonata) into ``out_dir`` (created if needed) as ``NAME.mid``,
    ``NAME.musicxml`` and, when FluidSynth and a GM soundfont are installed, ``NAME.wav``."""
    out = Path(check_output_folder(out_dir, "the demo's files into"))
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(piece).stem
    wav: str | None = str(out / f"{stem}.wav")
    reason = None
    try:
        find_fluidsynth()
        find_soundfont()
    except MissingSynthesizerError as exc:
        wav, reason = None, str(exc)
    summary = render_file(piece, midi=str(out / f"{stem}.mid"), musicxml=str(out / f"{stem}.musicxml"), wav=wav)
    if reason:
        summary.skipped.append(f"{stem}.wav: {reason}")
    return summary


def register(sub) -> None:
    p = sub.add_parser("render", help="develop a program and write MIDI (and MusicXML, WAV) files",
                       description="Develop FILE and write what its players play. Prints the files written, "
                                   "the players, the number of notes and the length in bars and in time.")
    p.add_argument("file", metavar="FILE", help="the .lsys or .cell program")
    p.add_argument("-o", "--output", metavar="OUT.mid", help="Standard MIDI File to write")
    p.add_argument("--musicxml", metavar="OUT.musicxml", help="also write MusicXML")
    p.add_argument("--wav", metavar="OUT.wav", help="also write audio (FluidSynth, General-MIDI soundfont)")
    p.add_argument("-n", "--steps", type=int, metavar="N", help="play derivation steps 0..N (default: the "
                   "file's 'set steps', else 1)")
    p.add_argument("--beats", type=float, metavar="B", help="stop after B beats")
    p.add_argument("--seed", type=int, metavar="S", help="random seed (overrides the file's 'seed')")
    p.add_argument("--interpret", choices=INTERPRET_MODES, help="play every derivation word in turn (all) or "
                   "only the last (final); default: the file's 'interpret', else all")
    p.add_argument("--max-modules", type=int, metavar="N",
                   help="word size limit in modules (default 10,000,000)")
    p.add_argument("--take", metavar="TAKE.json", help="a take of a live performance (play --take): the live "
                   "names read what arrived in it, so the render is what was heard")
    p.add_argument("--pianoroll", metavar="OUT.png", help="also draw the piano roll (the GUI's widget, headless)")
    p.add_argument("--progress", action="store_true", help="show progress from the start (by default it "
                   "appears once a render has taken more than a second)")
    p.set_defaults(func=cmd_render)


class Terminated(SystemExit):
    """SIGTERM during a render: unwinds like an exception (temporary files removed), exits 143."""


@contextlib.contextmanager
def _terminate_cleanly():
    """Turn SIGTERM into :class:`Terminated` while rendering (the default action would kill the process
    mid-write and leave its temporary files); the previous handler comes back afterwards."""
    def on_term(signum, frame):
        print("lsys-studio render: terminated by SIGTERM; unfinished files were removed", file=sys.stderr)
        raise Terminated(128 + signal.SIGTERM)

    try:
        previous = signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not the main thread (a test or an embedding): leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def cmd_render(args) -> int:
    if not (args.output or args.musicxml or args.wav or args.pianoroll):
        raise UsageError("nothing to write: give -o OUT.mid (and/or --musicxml, --wav, --pianoroll)")
    if args.steps is not None and args.steps < 0:
        raise UsageError("-n/--steps must be 0 or more")
    if not os.path.exists(args.file):
        raise UsageError(f"no such file: {args.file}")
    check_paths([args.file], [(args.output, "MIDI file"), (args.musicxml, "MusicXML file"),
                              (args.wav, "WAV file"), (args.pianoroll, "piano roll")])
    progress = _Progress(after=0.0 if args.progress else 1.0)
    with _terminate_cleanly(), output_group():  # the piano roll too: every file, or none
        try:
            summary = render_file(args.file, midi=args.output, musicxml=args.musicxml, wav=args.wav,
                                  steps=args.steps, beats=args.beats, seed=args.seed, interpret=args.interpret,
                                  size_limit=args.max_modules, progress=progress, take=args.take)
        finally:
            progress.done()
        if args.pianoroll:
            from ui.pianoroll import render_png  # the GUI's own widget, drawn off screen

            render_png(summary.performance, args.pianoroll)
            summary.written.append(("piano roll", args.pianoroll))
    for w in summary.warnings:
        print(w.format(), file=sys.stderr)
    print(summary.text())
    return 0
