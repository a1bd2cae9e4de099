"""Issue 20 §5: a command whose output cannot be written ends cleanly (main printed BrokenPipeError or
OSError tracebacks), evolve --force removes a linked generation without following it, and a timed growth
error names the command-line option."""

from __future__ import annotations

import os
import subprocess
import sys

from support.paths import REPO

from lsys_studio.cli import main


def _cli(*args, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "lsys_studio.cli", *args], env=env, stderr=subprocess.PIPE,
                          timeout=120, **kw)


def test_derive_into_a_closed_pipe_ends_quietly(tmp_path):
    f = tmp_path / "g.lsys"
    f.write_text("axiom: C;\nC -> C D;\n")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    p = subprocess.Popen([sys.executable, "-m", "lsys_studio.cli", "derive", str(f), "-n", "400", "--all"],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.read(10)
    p.stdout.close()  # what `| head -c 10` does
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 0
    assert "Traceback" not in err and "BrokenPipe" not in err


def test_derive_onto_a_full_disk_says_so(tmp_path):
    f = tmp_path / "g.lsys"
    f.write_text("axiom: C;\nC -> C D;\n")
    with open("/dev/full", "w") as full:
        r = _cli("derive", str(f), "-n", "40", "--all", stdout=full)
    err = r.stderr.decode()
    assert r.returncode == 1 and "Traceback" not in err
    assert "lsys-studio derive: cannot write the output: No space left on device" in err


def test_evolve_force_removes_a_linked_generation_without_following_it(tmp_path, capsys):
    (tmp_path / "e.lsys").write_text("axiom: C E G;\nC -> C D;\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("mine")
    out = tmp_path / "out"
    out.mkdir()
    (out / "gen-001").symlink_to(elsewhere)
    assert main(["evolve", str(tmp_path / "e.lsys"), "--children", "2", "--generations", "1", "-o", str(out),
                 "--force"]) == 0
    assert (elsewhere / "keep.txt").read_text() == "mine"
    assert (out / "gen-001").is_dir() and not (out / "gen-001").is_symlink()


def test_a_timed_growth_error_names_max_modules(tmp_path, capsys):
    f = tmp_path / "t.lsys"
    f.write_text("set beats = 40;\naxiom: (A, 0);\n(A, 1) -> (A, 0) (A, 0);\n")
    assert main(["render", str(f), "-o", str(tmp_path / "t.mid"), "--max-modules", "100"]) == 1
    err = capsys.readouterr().err
    assert "--max-modules" in err and "size_limit=" not in err
