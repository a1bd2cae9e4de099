"""Issue 20 acceptance: a resource-limit fuzz. Each hostile input (macro depth, settings, operator chains,
nesting, data files, archives) runs as an ``lsys-studio`` command under an address-space cap of 2 GB
(``RLIMIT_AS``) and a CPU cap; every run must end within 10 s of CPU time, exit 0, 1 or 2, print no traceback,
and locate its message (``file:line:col``) whenever the fault is in a program text.

The runs are forks of one interpreter that imported the command line once (tests/support/cli_forkserver.py):
the CPU judged is the fork's own plus that start-up, as a fresh ``lsys-studio`` process would spend, without
paying the start-up 54 times. Time is judged by CPU only: a run that makes no CPU progress for IDLE_SECONDS is
blocked (a FIFO) and killed; a busy machine makes a run wait, not fail."""

from __future__ import annotations

import json
import os
import re
import resource
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from support.paths import REPO

AS_LIMIT = 2 * 1024 ** 3
CPU_SECONDS = 10
IDLE_SECONDS = 30  # no CPU progress for this long: the run is blocked (a FIFO, a sleep), not slow
WALL_SECONDS = 600  # only the harness's own runaway checks below; the fuzz runs are judged by CPU


def _limits() -> None:  # pragma: no cover - runs in the child
    resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT, AS_LIMIT))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_SECONDS, CPU_SECONDS + 1))


def _bomb(k: int) -> str:
    return "\n".join(["#define A0 F", *(f"#define A{i} A{i - 1} A{i - 1}" for i in range(1, k + 1)),
                      f"axiom: A{k};"]) + "\n"


_GROW = "system grow { module a { rules: : age > timestep : -> a a; } } a;\n"
_RD = (REPO / "grammars" / "cell_reaction_diffusion.cell").read_text()


def _nested_systems(n: int) -> str:
    s = "system s0 { module a { } } a;"
    for i in range(1, n):
        s = f"system s{i} {{ {s} }} a;"
    return s + "\n"


#: (case id, file name, program text, command); TEXT cases must locate their message when they fail.
PROGRAMS = [
    *((f"macro-{k}", "m.lsys", _bomb(k), "check") for k in (14, 17, 20, 28, 60)),
    ("macro-self", "m.lsys", "#define A A A\naxiom: A;\n", "check"),
    ("macro-fn", "m.lsys", "#define D(x) x x x x\naxiom: " + "D(" * 12 + "F" + ")" * 12 + ";\n", "check"),
    *((f"set-{key}-{v}", "s.cell", f"set {key} = {v};\n" + _GROW, "trace")
      for key in ("resolution", "control", "timestep") for v in ("1e-300", "1e-7", "0", "-1")),
    ("set-steps", "s.lsys", "set steps = 1000000000;\naxiom: C;\nC -> C;\n", "render"),
    ("set-steps-silent", "s.lsys", "set steps = 1000000000;\naxiom: X;\nX -> X;\n", "render"),
    ("set-beats-huge", "s.lsys", "set beats = 1e300;\nset steps = 1000000000;\naxiom: C;\nC -> C;\n", "render"),
    ("set-bpm-tiny", "s.lsys", "set bpm = 1e-300;\naxiom: C;\n", "render"),
    ("set-step-beats", "s.lsys", "set step_beats = 1e-300;\nset steps = 100000000;\naxiom: C;\nC -> C;\n",
     "render"),
    ("pool-negative", "p.cell", "pool limit(-1);\n" + _GROW, "check"),
    ("grid-huge", "p.cell", "system g() { pool grid(1e9, 1e9); module R() { } } R();\n", "check"),
    ("stiff", "rd.cell", _RD.replace("real Da = 0.125;", "real Da = 9007199254740993;"), "trace"),
    *((f"unary{op}", "u.lsys", "axiom: A(" + op * 990 + "1);\n", "check") for op in "-!+"),
    ("plus-993", "c.lsys", "set k = " + "+".join(["1"] * 993) + ";\naxiom: C;\n", "check"),
    ("pow-990", "c.lsys", "axiom: A(" + "^".join(["1"] * 990) + ");\n", "check"),
    ("succ-199", "c.lsys", "axiom: A(1);\nA(x) -> A(" + "+".join(["x"] * 199) + ");\n", "render"),
    ("and-100", "c.lsys", "axiom: A(1);\nA(x) : " + " && ".join(["x > 0"] * 100) + " -> A(x);\n", "render"),
    ("timed-200", "t.lsys", "set beats = 8;\naxiom: (A(1), 0);\n(A(i), 1) -> (A(" + "+".join(["i"] * 200)
     + "), 0);\n", "render"),
    ("cell-200", "c.cell", "system s { module a(real x) { rules: : TRUE : -> a(" + "+".join(["x"] * 200)
     + "); } } a(1);\n", "trace"),
    ("parens-300", "n.lsys", "axiom: A(" + "(" * 300 + "1" + ")" * 300 + ");\n", "check"),
    ("brackets-300", "n.lsys", "axiom: " + "[" * 300 + "C" + "]" * 300 + ";\n", "check"),
    ("calls-300", "n.lsys", "axiom: A(" + "sin(" * 300 + "1" + ")" * 300 + ");\n", "check"),
    ("systems-496", "n.cell", _nested_systems(496), "check"),
    ("missing-semicolon-1MB", "big.lsys", "axiom: A;\n" + "".join(f"// filler {i:07d} " + "." * 60 + "\n"
                                                                  for i in range(7000)) + "A -> B C\n"
     + "".join(f"// filler {i:07d} " + "." * 60 + "\n" for i in range(7000)) + "B -> C;\n", "check"),
    *((f"data-{name}-{line:g}", "d.lsys", f'axiom: A(data("{name}", {line}));\n', "derive")
      for name, line in (("fifo", 1), ("sparse.dat", 1), ("big.txt", 1), ("big.txt", 1e300), ("bad.txt", 2),
                         ("folder", 1), ("zero", 1), ("../outside.txt", 1))),
]


def _data_files(folder: Path) -> None:
    os.mkfifo(folder / "fifo")
    with open(folder / "sparse.dat", "wb") as f:
        f.truncate(3 * 1024 ** 3)
    with open(folder / "big.txt", "w") as f:  # 50 MB of numbers: over the cap
        line = "1234567.125\n" * 4096
        for _ in range(1100):
            f.write(line)
    (folder / "bad.txt").write_text("1\nnot-a-number\n")
    (folder / "folder").mkdir()
    (folder / "zero").symlink_to("/dev/zero")
    (folder.parent / "outside.txt").write_text("1\n")


def _archives(folder: Path) -> list[tuple[str, list[str]]]:
    bomb = folder / "bomb.mxl"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("META-INF/container.xml", '<container><rootfiles><rootfile full-path="s.xml"/></rootfiles>'
                                             '</container>')
        z.writestr("s.xml", "<score-partwise>" + " " * (400 * 1024 * 1024) + "</score-partwise>")
    (folder / "bogus.mid").write_bytes(b"MThd" + struct.pack(">I", 0xFFFFFFF0) + b"\x00\x00\x00\x01\x01\xe0")
    (folder / "div0.mid").write_bytes(b"MThd" + struct.pack(">IHHH", 6, 0, 1, 0)
                                      + b"MTrk" + struct.pack(">I", 8) + b"\x00\x90\x3c\x40\x60\x80\x3c\x00")
    (folder / "track.mid").write_bytes(b"MThd" + struct.pack(">IHHH", 6, 0, 1, 480)
                                       + b"MTrk" + struct.pack(">I", 0x7FFFFFFF) + b"\x00\x90")
    (folder / "notzip.mxl").write_bytes(b"PK\x03\x04" + b"\x00" * 100)
    out = str(folder / "learned.lsys")
    return [(name, ["markov", "learn", str(folder / name), "--durations", "-o", out])
            for name in ("bomb.mxl", "bogus.mid", "div0.mid", "track.mid", "notzip.mxl")]


class ForkServer:
    """The child interpreter that runs each command in a fresh fork under the caps (see the module docstring)."""

    def __init__(self) -> None:
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        self.proc = subprocess.Popen([sys.executable, str(REPO / "tests" / "support" / "cli_forkserver.py"),
                                      str(AS_LIMIT), str(CPU_SECONDS), str(IDLE_SECONDS)], env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.startup_cpu = json.loads(self.proc.stdout.readline())["startup_cpu"]

    def run(self, args: list[str], cwd: Path, stderr: Path) -> dict:
        self.proc.stdin.write(json.dumps({"args": args, "cwd": str(cwd), "stderr": str(stderr)}) + "\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(WALL_SECONDS)


@pytest.fixture(scope="module")
def server():
    s = ForkServer()
    yield s
    s.close()


def _command(cmd: str, path: Path) -> list[str]:
    if cmd == "render":
        return ["render", str(path), "-o", str(path.with_suffix(".mid"))]
    if cmd == "trace":
        return ["trace", str(path), "--steps", "3"]
    if cmd == "derive":
        return ["derive", str(path), "-n", "1"]
    return ["check", str(path)]


_ARCHIVES = ("bomb.mxl", "bogus.mid", "div0.mid", "track.mid", "notzip.mxl")
CASES = [cid for cid, *_ in PROGRAMS] + [f"archive-{name}" for name in _ARCHIVES]


@pytest.fixture(scope="module")
def fuzz_runs(tmp_path_factory) -> dict[str, tuple[list[str], bool]]:
    """The work folder with every program, data file and archive; case id -> (arguments, in a program text)."""
    work = tmp_path_factory.mktemp("fuzz") / "work"
    work.mkdir()
    _data_files(work)
    runs = {}
    for i, (cid, name, text, cmd) in enumerate(PROGRAMS):
        path = work / f"{i:02d}-{name}"
        path.write_text(text)
        runs[cid] = (_command(cmd, path), True)
    for name, args in _archives(work):
        runs[f"archive-{name}"] = (args, False)
    assert sorted(runs) == sorted(CASES)
    return runs


@pytest.mark.parametrize("case", CASES)
def test_a_hostile_input_ends_bounded_with_a_clean_message(fuzz_runs, server, case, tmp_path):
    args, in_text = fuzz_runs[case]
    cwd = Path(args[-1]).parent if args[0] != "markov" else Path(args[2]).parent
    got = server.run(args, cwd, tmp_path / "stderr.txt")
    code, err = got["code"], (tmp_path / "stderr.txt").read_text(errors="replace")
    cpu = got["cpu"] + server.startup_cpu  # what a fresh process would spend: its start-up and the command
    print(f"\n{case}: exit {code}, {cpu:.1f} s CPU ({got['cpu']:.1f} s after start-up), {got['wall']:.1f} s wall")
    assert not got["blocked"], f"no CPU progress for {IDLE_SECONDS} s: blocked; {err[-300:]}"
    assert code in (0, 1, 2), f"exit {code} after {cpu:.1f} s CPU: {err[-300:]}"
    assert "Traceback" not in err, err[-600:]
    assert cpu <= CPU_SECONDS
    message = "".join(line for line in err.splitlines(True) if not line.startswith("render: "))
    assert len(message) < 4000, f"a {len(message):,}-character message"  # progress lines (every 0.5 s) not counted
    if code != 0 and in_text:
        assert re.search(r"\.(lsys|cell):\d+:\d+: error: ", err), f"message not located: {err[-300:]}"
    elif code != 0:
        assert err.startswith("lsys-studio "), f"unclear message: {err[-300:]}"


def test_the_fuzz_covers_every_family():
    families = {c.split("-")[0].rstrip("-!+") for c in CASES}
    assert {"macro", "set", "unary", "plus", "parens", "systems", "data", "archive"} <= families
    assert len(CASES) >= 50


def _tight_limits() -> None:  # pragma: no cover - runs in the child
    resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT, AS_LIMIT))
    resource.setrlimit(resource.RLIMIT_CPU, (1, 2))


def test_the_caps_stop_a_runaway_child(tmp_path):
    """The harness itself can fail: a child that spins is killed by the CPU cap (a signal, not exit 0/1/2),
    one that asks for 3 GB gets a MemoryError traceback; both are what the checks above refuse."""
    spin = subprocess.run([sys.executable, "-c", "while True:\n    pass\n"], preexec_fn=_tight_limits,
                          timeout=WALL_SECONDS)
    assert spin.returncode not in (0, 1, 2)
    hog = subprocess.run([sys.executable, "-c", "x = bytearray(3 * 1024 ** 3)"], preexec_fn=_limits,
                         stderr=subprocess.PIPE, timeout=WALL_SECONDS)
    assert hog.returncode == 1 and b"MemoryError" in hog.stderr
