"""docs/tutorial.md (issue 14): every listing is a file in grammars/tutorial/, the same text, and renders."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from lsys_studio.cli.render import render_file

ROOT = Path(__file__).resolve().parents[2]
DOC = (ROOT / "docs" / "tutorial.md").read_text()
LISTINGS = re.findall(r"`(grammars/tutorial/[\w.]+)`:\n\n```\w+\n(.*?)\n```", DOC, re.S)


def test_the_tutorial_shows_every_tutorial_file():
    shown = {name for name, _text in LISTINGS}
    assert shown == {f"grammars/tutorial/{p.name}" for p in (ROOT / "grammars" / "tutorial").iterdir()}


@pytest.mark.parametrize("name, text", LISTINGS, ids=[n for n, _t in LISTINGS])
def test_each_listing_is_its_file_and_renders(name, text):
    assert (ROOT / name).read_text().rstrip() == text
    summary = render_file(ROOT / name)
    assert summary.notes > 0 and not summary.warnings


def test_the_tutorial_sonatas_are_in_sonata_form():
    summary = render_file(ROOT / "grammars/tutorial/sonata_3_form.cell")
    assert "sections: exposition (bar 1), development (bar 13), recapitulation (bar 17), coda (bar 29)" in \
        summary.text()  # the render summary names the form
    form = summary.performance
    sections = [m.text for m in form.events if type(m).__name__ == "Marker" and m.kind == "section"]
    assert sections == ["exposition", "development", "recapitulation", "coda"]
    assert [p.name for p in form.players] == ["violin", "piano", "cello"]
    keys = [(k.start_beats, k.sharps) for k in form.events if type(k).__name__ == "KeySignature"]
    assert (16.0, 1) in keys and (48.0, -1) not in keys and (56.0, -1) in keys  # G in the bridge, F in dev.
    little = render_file(ROOT / "grammars/tutorial/sonatina.lsys").performance
    marks = [m.text for m in little.events if type(m).__name__ == "Marker" and m.kind == "section"]
    assert marks == ["exposition", "development", "recapitulation"]
