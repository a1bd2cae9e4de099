"""What a new user tripped on in the command line (new-user report items 1-3, 11, 12, 14, 15, 18-21):
real files, the real command in a subprocess, exit codes and stderr text, and never a traceback."""

import json
import os
import subprocess
import sys
import time

import pytest
from support.paths import REPO

from lsys_studio.develop.engines import compile_model

GRAMMARS = REPO / "grammars"
ROOT = GRAMMARS.parent


def run(*args, cwd=None, env=None):
    r = subprocess.run([sys.executable, "-m", "lsys_studio.cli", *map(str, args)], capture_output=True,
                       text=True, cwd=cwd, timeout=240, env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})})
    assert "Traceback" not in r.stderr, r.stderr
    return r


def test_derive_of_a_cell_program_points_to_trace():
    r = run("derive", GRAMMARS / "cell_scale.cell")
    assert r.returncode == 2
    assert "derive reads .lsys programs; for a .cell program use 'lsys-studio trace" in r.stderr


def test_trace_of_an_lsys_program_points_to_derive(tmp_path):
    (tmp_path / "g.lsys").write_text("axiom: C;\nC -> C D;\n")
    r = run("trace", tmp_path / "g.lsys")
    assert r.returncode == 2 and "derive" in r.stderr and "--all" in r.stderr


@pytest.mark.parametrize("argv, message", [
    (["geometry", GRAMMARS / "turtle_plant_3d.lsys", "-o", "{missing}/x.obj"],
     "cannot write OBJ file {missing}/x.obj: folder {missing} does not exist"),
    (["sonify", GRAMMARS / "hilbert_11_2.lsys", "-o", "{missing}/x.mid"],
     "cannot write MIDI file {missing}/x.mid: folder {missing} does not exist"),
    (["sonify", GRAMMARS / "hilbert_11_2.lsys", "-o", "{tmp}/x.mid", "--musicxml", "{missing}/h.xml"],
     "cannot write MusicXML file {missing}/h.xml: folder {missing} does not exist"),
    (["markov", "learn", GRAMMARS / "no-such.mid", "-o", "{missing}/m.lsys"],
     "cannot write .lsys program {missing}/m.lsys: folder {missing} does not exist"),
    (["render", GRAMMARS / "default.lsys", "-o", "{tmp}/x.mid", "--pianoroll", "{missing}/x.png"],
     "cannot write piano roll {missing}/x.png: folder {missing} does not exist"),
    (["geometry", GRAMMARS / "turtle_plant_3d.lsys", "-o", "{tmp}"], "cannot write OBJ file {tmp}: it is a folder"),
    (["render", GRAMMARS / "default.lsys", "-o", "{file}/x.mid"],
     "cannot write MIDI file {file}/x.mid: folder {file} is a file, not a folder"),
    (["evolve", GRAMMARS / "default.lsys", "-o", "{file}"],
     "cannot write the generations into {file}: it is a file, not a folder"),
    (["evolve", GRAMMARS / "default.lsys", "-o", "{missing}/a/b"],
     "cannot write the generations into {missing}/a/b: folder {missing}/a does not exist"),
])
def test_every_output_path_is_checked_before_any_work(tmp_path, argv, message):
    names = {"missing": tmp_path / "nonexist", "tmp": tmp_path, "file": tmp_path / "taken.txt"}
    (tmp_path / "taken.txt").write_text("keep me")
    r = run(*[str(a).format(**names) for a in argv])
    assert r.returncode == 2
    assert r.stderr.strip().endswith(message.format(**names)), r.stderr
    assert ".tmp" not in r.stderr  # never the temporary file's name
    assert (tmp_path / "taken.txt").read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.txt"]  # nothing written


def test_atomic_write_names_the_target_not_its_temporary_file(tmp_path):
    from lsys_studio.errors import UsageError
    from lsys_studio.export.atomic import atomic_write

    with pytest.raises(UsageError, match="folder .*nonexist does not exist"), \
            atomic_write(tmp_path / "nonexist" / "x.txt", "w") as f:
        f.write("never")


@pytest.mark.parametrize("command", ["render", "play"])
def test_render_and_play_take_n_like_derive(tmp_path, command):
    (tmp_path / "g.lsys").write_text("axiom: C;\nC -> C E;\n")
    if command == "render":
        r = run("render", tmp_path / "g.lsys", "-n", "2", "-o", tmp_path / "x.mid")
        assert r.returncode == 0
        assert "6 notes from derivation steps 0..2 in turn" in r.stdout  # C, C E, C E E
    r = run(command, tmp_path / "g.lsys", "-n", "-1", "-o" if command == "render" else "--sync",
            tmp_path / "x.mid" if command == "render" else "free")
    assert r.returncode == 2 and "-n/--steps must be 0 or more" in r.stderr


def test_an_unknown_option_shows_the_sub_commands_usage(tmp_path):
    r = run("render", GRAMMARS / "default.lsys", "--bogus", "-o", tmp_path / "x.mid")
    assert r.returncode == 2
    assert r.stderr.startswith("usage: lsys-studio render ")
    assert "unrecognized arguments: --bogus" in r.stderr
    r = run("markov", "learn", "x.mid", "-o", tmp_path / "m.lsys", "--bogus")
    assert r.stderr.startswith("usage: lsys-studio markov learn ")


def test_render_reaching_the_size_limit_fails_before_playing_at_the_growing_production(tmp_path):
    grow = tmp_path / "grow.lsys"
    grow.write_text("// doubles\naxiom: C;\nE -> E;\n  C -> C C;\n")
    t0 = time.monotonic()
    r = run("render", grow, "--steps", "40", "-o", tmp_path / "x.mid")
    took = time.monotonic() - t0
    assert r.returncode == 1
    assert r.stderr.splitlines() == [
        f"{grow}:4:3: error: derivation step 24 would make a word of 16,777,216 modules, more than the limit "
        "of 10,000,000 (raise it with --max-modules N)", "      C -> C C;", "      ^"]
    assert "render: derivation step" not in r.stderr  # it never started playing
    assert not (tmp_path / "x.mid").exists()
    assert took < 30  # the report's 66 s played 2^24 notes first; the prediction takes milliseconds
    r = run("render", grow, "--steps", "40", "--max-modules", "1000", "-o", tmp_path / "x.mid")
    assert "derivation step 10 would make a word of 1,024 modules" in r.stderr


def test_the_prediction_is_the_derivations_own_error(tmp_path):
    from lsys_studio.errors import GrowthLimitError
    from lsys_studio.lang.loader import load

    model = load("axiom: A B;\nA -> A B;\nB -> A;\n")  # Fibonacci lengths
    compiled = compile_model(model, 1000)
    with pytest.raises(GrowthLimitError) as derived:
        compiled.derive(30)
    with pytest.raises(GrowthLimitError) as predicted:
        compiled.check_growth(30)
    assert str(predicted.value) == str(derived.value)
    assert "derivation step 14 would make a word of 1,597 modules" in str(predicted.value)
    compiled.check_growth(13)  # the last step within the limit
    compile_model(load("axiom: A;\nA -> B;\nB -> A;\n"), 10).check_growth(10**9)  # cycling counts end at once


def test_a_growth_limit_in_a_parametric_system_points_at_its_growing_production(tmp_path):
    from lsys_studio.errors import GrowthLimitError
    from lsys_studio.lang.loader import load

    model = load("axiom: B(1) A(1);\nB(x) -> B(x);\nA(x) -> A(x) A(x + 1);\n")
    with pytest.raises(GrowthLimitError) as err:
        compile_model(model, 100).derive(20)
    d = err.value.diagnostics[0]
    assert (d.line, d.column) == (3, 1) and "--max-modules N" in d.message and "size_limit=" not in d.message


def test_division_by_zero_puts_its_caret_on_the_sub_expression(tmp_path):
    div = tmp_path / "div0.lsys"
    div.write_text("axiom: A(1);\nA(x) -> A(x + 1) B(x/0);\n")
    r = run("derive", div, "-n", "2")
    assert r.returncode == 1
    assert r.stderr.splitlines() == [
        f"{div}:2:20: error: division by zero (rewriting A(1) at derivation step 1)",
        "    A(x) -> A(x + 1) B(x/0);", "                       ^"]
    div.write_text("axiom: A(1) B(0);\nA(x) < B(y) : 1 < 2 -> B(x + 3 * (y / (x - 1)));\n")
    r = run("derive", div, "-n", "1")
    assert r.stderr.splitlines()[0] == f"{div}:2:35: error: division by zero (rewriting B(0) at derivation step 1)"


def test_check_skips_files_that_are_not_programs_and_names_folders(tmp_path):
    (tmp_path / "README.md").write_text("# Example programs\n")
    (tmp_path / "notes.txt").write_text("axiom: A;\n")
    (tmp_path / "a.lsys").write_text("axiom: A;\nA -> A B;\n")
    (tmp_path / "adir").mkdir()
    r = run("check", "README.md", "a.lsys", "notes.txt", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout == "a.lsys: ok\n"
    assert r.stderr.splitlines() == ["README.md: warning: skipped: not a program (expected .lsys or .cell)",
                                     "notes.txt: warning: skipped: not a program (expected .lsys or .cell)"]
    r = run("check", "notes.txt", cwd=tmp_path)
    assert r.returncode == 2 and "notes.txt: not a program: expected .lsys or .cell" in r.stderr
    r = run("check", "adir", "a.lsys", cwd=tmp_path)
    assert r.returncode == 2 and "adir is a folder, not a program" in r.stderr and r.stdout == "a.lsys: ok\n"
    assert "Errno" not in r.stderr
    r = run("check", *sorted(str(p) for p in GRAMMARS.iterdir() if p.is_file()))
    assert r.returncode == 0 and "README.md: warning: skipped" in r.stderr


def test_markov_says_a_missing_input_does_not_exist(tmp_path):
    r = run("markov", "learn", "nope.mid", "-o", "m.lsys", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.strip().endswith("nope.mid does not exist") and "Errno" not in r.stderr
    r = run("markov", "learn", tmp_path, "-o", tmp_path / "m.lsys")
    assert r.returncode == 2 and f"{tmp_path} is a folder, not a music file" in r.stderr


def _evolve(tmp_path, out, *extra, generations=1):
    return run("evolve", GRAMMARS / "default.lsys", "-o", out, "--children", "2", "--workers", "1",
               "--generations", generations, *extra, cwd=tmp_path)


def test_evolve_refuses_an_earlier_runs_folder_unless_forced(tmp_path):
    assert _evolve(tmp_path, "run", generations=2).returncode == 0
    assert (tmp_path / "run" / "gen-002").is_dir()
    (tmp_path / "run" / "mine.txt").write_text("my notes")
    r = _evolve(tmp_path, "run")
    assert r.returncode == 2 and "run is not empty" in r.stderr and "--force" in r.stderr
    assert (tmp_path / "run" / "gen-002").is_dir()  # nothing was touched
    r = _evolve(tmp_path, "run", "--force")
    assert r.returncode == 0 and "evolve: 1 generation written to run/" in r.stdout
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["g000.lsys", "gen-001", "lineage.json",
                                                                    "mine.txt"]
    lineage = json.loads((tmp_path / "run" / "lineage.json").read_text())
    assert all(not f.startswith("gen-002") for f in lineage.get("files", {}).values())
    (tmp_path / "empty").mkdir()
    assert _evolve(tmp_path, "empty").returncode == 0


def test_evolve_rejects_zero_workers_and_children(tmp_path):
    r = _evolve(tmp_path, "run", "--workers", "0")
    assert r.returncode == 2 and "--workers must be 1 or more" in r.stderr
    r = run("evolve", GRAMMARS / "default.lsys", "-o", tmp_path / "r", "--children", "0")
    assert r.returncode == 2 and "--children must be 1 or more" in r.stderr
    assert not (tmp_path / "run").exists() and not (tmp_path / "r").exists()


def test_counts_are_pluralised(tmp_path):
    (tmp_path / "one.lsys").write_text("axiom: C;\n")
    r = run("render", tmp_path / "one.lsys", "-n", "0", "-o", tmp_path / "x.mid")
    assert "1 player: player (1 note, channel 1" in r.stdout
    assert "\n1 note from derivation step 0 in turn; " in r.stdout and "(1 beat)" in r.stdout


def test_plural():
    from lsys_studio.cli import plural

    assert [plural(0, "note"), plural(1, "note"), plural(2, "vertex", "vertices"), plural(12345, "module")] == \
        ["0 notes", "1 note", "2 vertices", "12,345 modules"]


def _help(*command):
    r = run(*command, "--help")
    assert r.returncode == 0
    return r.stdout


def test_every_sub_command_has_a_description_and_help_for_its_positionals():
    from lsys_studio.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        assert p.description, f"{name} has no description"
        for action in p._actions:
            if not action.option_strings and action.dest not in ("markov_command",):
                assert action.help, f"{name}'s {action.dest} has no help"
    text = _help("evolve")
    assert "``" not in text and "gen-001/" in text
    assert "(default: demo-output)" in _help("demo")


def test_demo_says_where_its_files_are(tmp_path):
    r = run("demo", "--no-gui", "-o", "out", cwd=tmp_path)
    assert r.returncode == 0
    first = r.stdout.splitlines()[0]
    assert str(GRAMMARS / "showcase" / "sonata.cell") in first and str(tmp_path / "out") in first


def test_pianoroll_render_drops_only_qts_known_harmless_line(tmp_path):
    r = run("render", GRAMMARS / "default.lsys", "-o", tmp_path / "x.mid", "--pianoroll", tmp_path / "x.png",
            env={"QT_QPA_PLATFORM": "offscreen", "DISPLAY": ""})
    assert r.returncode == 0 and (tmp_path / "x.png").stat().st_size > 1000
    assert "propagateSizeHints" not in r.stderr
