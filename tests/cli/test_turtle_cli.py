"""``lsys-studio geometry`` and ``lsys-studio sonify``: real files written and read back (mido, music21)."""

import mido
import music21

from lsys_studio.cli import main


def test_geometry_writes_obj_and_says_what_it_drew(grammars, tmp_path, capsys):
    out = tmp_path / "tree.obj"
    assert main(["geometry", str(grammars / "turtle_5_1_tree.lsys"), "-n", "3", "--angle", "90", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"wrote {out} (OBJ): 1,024 vertices, 0 faces, 512 lines" in text
    assert "derivation 3 (1,388 modules): 512 lines, 0 cylinders, 0 primitives; bounds (-7, 0, 0) to (7, 15, 0)" in text
    assert sum(1 for line in out.read_text().splitlines() if line.startswith("v ")) == 1024


def test_geometry_of_a_program_that_draws_nothing_says_so(grammars, tmp_path, capsys):
    out = tmp_path / "melody.obj"
    assert main(["geometry", str(grammars / "default.lsys"), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "default.lsys draws nothing at derivation 5: its word has no turtle commands" in err
    assert out.exists()
    main(["geometry", str(grammars / "turtle_5_1_tree.lsys"), "-n", "1", "-o", str(out)])
    assert "draws nothing" not in capsys.readouterr().err


def test_sonify_writes_the_hilbert_melody_to_midi_and_musicxml(grammars, tmp_path, capsys):
    mid, xml = tmp_path / "hilbert.mid", tmp_path / "hilbert.musicxml"
    assert main(["sonify", str(grammars / "hilbert_11_2.lsys"), "-n", "2", "-o", str(mid), "--musicxml", str(xml)]) == 0
    assert "15 moves -> 6 notes (height map, C major, C3:C6), 8 beats" in capsys.readouterr().out
    f = mido.MidiFile(mid)
    t, ons = 0, []
    for msg in mido.merge_tracks(f.tracks):
        t += msg.time
        if msg.type == "note_on" and msg.velocity > 0:
            ons.append((t / f.ticks_per_beat, msg.note))
    assert ons == [(0, 50), (1, 48), (3, 50), (4, 52), (5, 53), (7, 52)]
    score = music21.converter.parse(str(xml))
    got = [(n.pitch.nameWithOctave, float(n.quarterLength)) for n in score.recurse().notes]
    assert got == [("D3", 1.0), ("C3", 2.0), ("D3", 1.0), ("E3", 1.0), ("F3", 2.0), ("E3", 1.0)]


def test_sonify_by_angles_in_a_minor_key(grammars, tmp_path, capsys):
    mid = tmp_path / "plant.mid"
    assert main(["sonify", str(grammars / "turtle_plant_3d.lsys"), "-n", "3", "--map", "angles", "--key", "Am",
                 "--range", "A2:A5", "-o", str(mid)]) == 0
    assert "angles map, A minor, A2:A5" in capsys.readouterr().out
    pitches = {m.note % 12 for tr in mido.MidiFile(mid).tracks for m in tr if m.type == "note_on"}
    assert pitches <= {9, 11, 0, 2, 4, 5, 7}  # only notes of A minor


def test_bad_options_and_programs_give_clear_errors(grammars, tmp_path, capsys):
    hil = str(grammars / "hilbert_11_2.lsys")
    assert main(["sonify", hil, "--key", "H", "-o", str(tmp_path / "x.mid")]) == 2
    assert "not a key: 'H'" in capsys.readouterr().err
    assert main(["sonify", hil, "--range", "C6:C3", "-o", str(tmp_path / "x.mid")]) == 2
    assert "the low note must be below the high note" in capsys.readouterr().err
    assert main(["geometry", str(tmp_path / "missing.lsys"), "-o", str(tmp_path / "x.obj")]) == 2
    bad = tmp_path / "bad.lsys"
    bad.write_text("axiom: F(1, 2);\n")
    assert main(["geometry", str(bad), "-o", str(tmp_path / "x.obj")]) == 1
    err = capsys.readouterr().err
    assert "bad.lsys:1:8: error: the turtle command F(l) takes at most 1 parameter, not 2" in err
    assert "    axiom: F(1, 2);\n           ^" in err
    assert not (tmp_path / "x.obj").exists()


def test_turtle_multi_letter_commands_need_no_declaration(tmp_path, capsys):
    src = tmp_path / "sx.lsys"
    src.write_text("axiom: F SX(2) F;\n")
    assert main(["geometry", str(src), "-o", str(tmp_path / "sx.obj")]) == 0
    captured = capsys.readouterr()
    assert "warning" not in captured.err
    assert "2 lines" in captured.out and "bounds (0, 0, 0) to (0, 2, 0)" in captured.out  # SX scales primitives only


def test_geometry_of_a_timed_system_at_a_time(tmp_path, capsys):
    src = tmp_path / "grow.lsys"
    src.write_text("module G; equiv F G; g_G(l, age, T) = age; axiom: (G(1), 0);\n")
    assert main(["geometry", str(src), "--time", "2.5", "-o", str(tmp_path / "g.obj")]) == 0
    assert "time 2.5: 1 line, 0 cylinders, 0 primitives; bounds (0, 0, 0) to (0, 2.5, 0)" in capsys.readouterr().out
