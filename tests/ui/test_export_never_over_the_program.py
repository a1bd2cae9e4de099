"""The studio's export refuses to write over the program it comes from (issue 20, part 1), with the same
check as the command line; the program keeps its text and the Messages panel says why."""

from __future__ import annotations


def test_exporting_over_the_open_program_is_refused(make_window, gui, tmp_path, qtbot):
    path = tmp_path / "tune.lsys"
    path.write_text((gui.grammars / "default.lsys").read_text())
    before = path.read_bytes()
    window = make_window(path)
    window.export("mid", path)
    qtbot.waitUntil(lambda: any("is the input" in r[2] for r in window.messages.rows()), timeout=10_000)
    assert path.read_bytes() == before
    out = tmp_path / "tune.mid"  # another name still exports
    window.export("mid", out)
    qtbot.waitUntil(out.is_file, timeout=10_000)
    assert out.read_bytes()[:4] == b"MThd" and path.read_bytes() == before
