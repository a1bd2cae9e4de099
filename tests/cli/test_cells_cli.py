"""The command line on cell programs: check, trace (the compact form of 9.3.3) and render to real files
read back with mido and music21."""

import mido
import pytest

from lsys_studio.cli import main

EXAMPLES = ["cell_oscillator.cell", "cell_scale.cell", "cell_reaction_diffusion.cell", "cell_legged_figure.cell",
            "cell_sub_lsystem.cell", "cell_grow.cell", "cell_triad.cell", "cell_sonata.cell",
            "cell_chord_progression.cell"]


def test_every_cell_example_checks_ok(cells, capsys):
    files = [str(cells.grammars / name) for name in EXAMPLES]
    assert main(["check", *files]) == 0
    out = capsys.readouterr().out
    assert out.count(": ok") == len(EXAMPLES)


def test_trace_prints_the_sub_lsystem_steps(cells, capsys):
    assert main(["trace", str(cells.grammars / "cell_sub_lsystem.cell"), "--steps", "5"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "s1::A",
        "I [s2::A] s1::A",
        "I [I s2::A] I [s2::A] s1::A",
        "I [I I s2::A] I [I s2::A] I [s2::A] s1::A",
        "I [I I I s2::A] I [I I s2::A] I [I s2::A] I [s2::A] s1::A",
    ]


def test_trace_every_and_pools_and_times(cells, capsys):
    assert main(["trace", str(cells.grammars / "cell_scale.cell"), "--steps", "3", "--every", "2", "--pools",
                 "--times"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "0\tpiece: <scale>", "0\tscale: scale::note(1)",
        "2\tpiece: <scale>", "2\tscale: scale::note(3)",
        "4\tpiece: <scale>", "4\tscale: scale::note(5)"]


def test_trace_reports_the_growth_limit_warning_once(cells, capsys):
    assert main(["trace", str(cells.grammars / "cell_grow.cell"), "--steps", "14", "--every", "0.0625"]) == 0
    captured = capsys.readouterr()
    sizes = [len(line.split()) for line in captured.out.splitlines()]
    assert sizes == [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 512, 512, 512, 512]
    assert captured.err.count("warning: the pool of system 'grow' would grow to 1024 cells") == 1


def test_trace_of_a_broken_program_prints_the_error_with_its_caret(tmp_path, capsys):
    bad = tmp_path / "bad.cell"
    bad.write_text("system s { module A() { rules: : age > 1 : A; } } A();\n")
    assert main(["trace", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "bad.cell:1:44: error: missing '->' before the successor cells" in err and "^" in err


@pytest.mark.parametrize("args", [["--steps", "-1"], ["--every", "0"], ["--system", "nope"]])
def test_trace_refuses_bad_options(cells, capsys, args):
    assert main(["trace", str(cells.grammars / "cell_scale.cell"), *args]) == 2


def test_render_scale_writes_a_midi_file_with_each_note_from_birth_to_death(cells, tmp_path, capsys):
    out = tmp_path / "scale.mid"
    assert main(["render", str(cells.grammars / "cell_scale.cell"), "-o", str(out)]) == 0
    mid = mido.MidiFile(out)
    on, off, t = {}, [], 0
    for msg in mido.merge_tracks(mid.tracks):
        t += msg.time
        if msg.type == "note_on" and msg.velocity > 0:
            on[msg.note] = t
        elif msg.type in ("note_off", "note_on"):
            off.append((msg.note, on.pop(msg.note) / mid.ticks_per_beat, t / mid.ticks_per_beat))
    assert off == [(p, float(k), float(k + 1)) for k, p in enumerate([60, 62, 64, 65, 67, 69, 71, 72])]


def test_render_sonata_to_musicxml_keeps_its_key_changes(cells, tmp_path):
    import music21

    mid, xml = tmp_path / "sonata.mid", tmp_path / "sonata.musicxml"
    assert main(["render", str(cells.grammars / "cell_sonata.cell"), "-o", str(mid), "--musicxml", str(xml)]) == 0
    score = music21.converter.parse(str(xml))
    sharps = [k.sharps for k in score.recurse().getElementsByClass("KeySignature")]
    assert 1 in sharps and -1 in sharps and 2 in sharps
    assert len(score.recurse().notes) == 84


def test_render_an_endless_program_asks_for_a_length(cells, tmp_path, capsys):
    code = main(["render", str(cells.grammars / "cell_chord_progression.cell"), "-o", str(tmp_path / "x.mid")])
    assert code == 2
    assert "grows for ever" in capsys.readouterr().err
    assert main(["render", str(cells.grammars / "cell_chord_progression.cell"), "-o", str(tmp_path / "x.mid"),
                 "--beats", "32"]) == 0
