"""The built-in synthesiser beside the MIDI-port path, in one run on a private JACK dummy server.

A four-player piece plays twice through the Conductor: (1) into the built-in synth (FluidSynth inside
LSys Studio, messages handed over early and rendered at their deadlines by FluidSynth's sequencer);
(2) the reference: into a JACK MIDI port of a separate ``fluidsynth`` process (the same library and
SoundFont, messages sent at their deadlines). A third process (tests/support/audio_peer.py) records the
audio of each; onsets are measured against the scheduled time of every note-on. CPU is the CPU time of
the processes that make the sound, per second of music.

    PYTHONPATH=. .venv/bin/python benchmarks/synth.py [--period 128]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.timing import jack_server  # noqa: E402  (the private dummy-driver server)
from lsys_studio.interpret.select import development_for  # noqa: E402
from lsys_studio.lang.loader import load  # noqa: E402
from lsys_studio.playback.conductor import Conductor  # noqa: E402

spec = importlib.util.spec_from_file_location("audio_peer", ROOT / "tests" / "support" / "audio_peer.py")
audio_peer = importlib.util.module_from_spec(spec)
spec.loader.exec_module(audio_peer)

#: Four players of sharp-attack instruments (FluidR3's own onsets: xylophone 0.5 ms, woodblock 2, vibraphone 2.5), in
#: eighth notes at 150 bpm, each on its own part of the beat grid, so every onset can be told apart.
PIECE = """set bpm = 150; set steps = 15;
axiom: EN C E G C5;
C -> D; D -> E; E -> G; G -> A; A -> C; C5 -> D5; D5 -> C5;
lsystem two { axiom: SN R EN G3 A3 E3 EN R; G3 -> A3; A3 -> E3; E3 -> G3; }
lsystem three { axiom: TN R WN C6; C6 -> D6; D6 -> C6; }
lsystem four { axiom: SN R R R SN C4 EN R G4 R; C4 -> D4; D4 -> C4; G4 -> A4; A4 -> G4; }
player one, program "Xylophone";
player two: two, program "Woodblock";
player three: three, program "Vibraphone";
player four: four, program "Xylophone";
"""


def cpu_of(pid: int) -> float:
    """CPU seconds (user + system) of a process, from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(output, ports: list[str], out_dir: Path, cpu_pids: list[int]) -> dict:
    deadlines: list[int] = []
    with audio_peer.recorder(ports, out_dir, name=f"bench-rec-{len(os.listdir(out_dir))}") as rec:
        c = Conductor(development_for(load(PIECE)), output=output)

        def on_sent(deadline, _sent, message):
            if message.type == "note_on" and message.velocity:
                deadlines.append(deadline)

        c.scheduler.on_sent = on_sent
        cpu0 = [cpu_of(p) for p in cpu_pids]
        t0 = time.monotonic()
        c.play()
        c.wait(120)
        c.drained(10)
        wall = time.monotonic() - t0
        cpu = sum(cpu_of(p) - c0 for p, c0 in zip(cpu_pids, cpu0, strict=True))
        time.sleep(0.3)
        c.close()
    times = sorted(set(round(t / 1e6) for t in deadlines))  # one onset per distinct millisecond
    delays = [d for d in audio_peer.onsets(rec.result, [t * 1_000_000 for t in times]) if d is not None]
    ms = 1000 * np.array(delays)
    return {"notes": len(deadlines), "onsets": len(times), "heard": len(delays),
            "worst": sorted(np.abs(ms))[-3:],
            "p50": float(np.median(ms)), "p99": float(np.percentile(np.abs(ms), 99)),
            "cpu": cpu / wall, "wall": wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--period", type=int, default=128)
    parser.add_argument("--rate", type=int, default=48000)
    args = parser.parse_args()
    os.environ["LSYS_MIDI_API"] = "jack"
    from lsys_studio.devices.midi_ports import MidiOutput
    from lsys_studio.devices.synth import BuiltinSynth, find_soundfont

    sf2 = find_soundfont()
    with jack_server(args.rate, args.period) as log, tempfile.TemporaryDirectory() as tmp:
        out_dir = Path(tmp)
        synth = BuiltinSynth(audio="jack", autoconnect=False, client_name="bench-builtin")
        built_in = run(synth, synth.ports, out_dir, [os.getpid()])
        synth.close()

        fluid = shutil.which("fluidsynth")
        if fluid is None:
            sys.exit("fluidsynth not found: run scripts/install-system-deps.sh")
        proc = subprocess.Popen([fluid, "-a", "jack", "-m", "jack", "-q", "-g", "0.5", "-r", str(args.rate),
                                 "-o", "audio.jack.id=bench-fs", "-o", "midi.jack.id=bench-fs-midi",
                                 "-o", "synth.reverb.active=0", "-o", "synth.chorus.active=0", str(sf2)],
                                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # its shell waits
        try:
            deadline = time.monotonic() + 15
            lsp = ""
            while time.monotonic() < deadline:
                lsp = subprocess.run(["jack_lsp", "-s", os.environ["JACK_DEFAULT_SERVER"]], capture_output=True,
                                     text=True).stdout
                if re.search(r"^bench-fs\S*:left", lsp, re.M) and "bench-fs-midi:midi" in lsp:
                    break
                time.sleep(0.1)
            midi_port = re.search(r"^bench-fs-midi:midi\S*", lsp, re.M).group(0)
            audio_ports = re.findall(r"^bench-fs\S*:(?:left|right)$", lsp, re.M)  # one JACK client holds both
            out = MidiOutput(midi_port)
            port_path = run(out, audio_ports, out_dir, [os.getpid(), proc.pid])
            out.close()
        finally:
            proc.terminate()
            proc.wait(10)
        xruns = log.read_text(errors="replace").count("XRun")
    period_ms = 1000 * args.period / args.rate
    print(f"four-player piece, JACK dummy {args.rate} Hz, period {args.period} ({period_ms:.2f} ms); {xruns} xrun lines")
    print(f"{'path':<34}{'notes':>6}{'heard':>12}{'onset p50':>11}{'|p99|':>9}{'CPU':>8}")
    for name, r in (("built-in synth (sequencer-timed)", built_in), ("MIDI port -> fluidsynth (reference)", port_path)):
        print(f"{name:<34}{r['notes']:>6}{r['heard']:>6}/{r['onsets']:<5}{r['p50']:>9.2f}ms{r['p99']:>7.2f}ms"
              f"{100 * r['cpu']:>7.1f}%")
    for name, r in (("built-in", built_in), ("MIDI port", port_path)):
        print(f"  {name}: worst |onset| {', '.join(f'{w:.2f}' for w in r['worst'])} ms")
    print(f"ratio built-in / MIDI port: onset |p99| {built_in['p99'] / max(port_path['p99'], 1e-9):.2f}, "
          f"CPU {built_in['cpu'] / max(port_path['cpu'], 1e-9):.2f}")


if __name__ == "__main__":
    main()
