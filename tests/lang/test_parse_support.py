"""Issue 13 target 3, the parse's surroundings: the nesting limit decided line by line (a line with more
openings than the limit by its peaks) equals the bracket-by-bracket scan; the collector is left as the caller
had it after a parse (on or off, nothing newly frozen, a frozen set untouched)."""

from __future__ import annotations

import gc

from hypothesis import given, settings
from hypothesis import strategies as st

from lsys_studio.lang import source
from lsys_studio.lang.lsys_parser import parse_lsys


def _scan_within_limit(text: str) -> bool:
    """The exact scan's verdict: a ')' at depth 0 closes nothing."""
    depth = 0
    for c in text:
        if c in "([{":
            depth += 1
            if depth > source.MAX_NESTING:
                return False
        elif c in ")]}" and depth:
            depth -= 1
    return True


_LINE = st.text(alphabet="([{)]}x ", max_size=300)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(_LINE, st.builds(lambda n, rest: "(" * n + rest, st.integers(100, 140), _LINE)),
                max_size=6))
def test_the_line_by_line_nesting_bound_is_the_exact_scan(lines):
    text = "\n".join(lines)
    assert source._nesting_within_limit(text) == _scan_within_limit(text)


def test_a_megabyte_axiom_row_with_hundreds_of_openings_is_within_the_limit():
    row = "F(1) [ + F(2) G ] - A(3, 4) " * 40  # 160 openings a line, never deeper than 2
    assert source._nesting_within_limit("\n".join([row] * 100))
    assert not source._nesting_within_limit("(" * 100 + "\n" + "[" * 29)


def test_a_parse_leaves_the_collector_as_it_was():
    frozen_before = gc.get_freeze_count()
    was = gc.isenabled()
    try:
        gc.enable()
        parse_lsys("axiom: F(1) [ + G ];\nF(x) : x < 2 -> F(x+1) G;\n", "gc.lsys")
        assert gc.isenabled() and gc.get_freeze_count() == frozen_before
        gc.disable()
        parse_lsys("axiom: F;\n", "gc.lsys")
        assert not gc.isenabled() and gc.get_freeze_count() == frozen_before
        gc.enable()
        keep = [object() for _ in range(10)]
        gc.freeze()  # as the studio's GcPolicy does: what is frozen stays frozen
        frozen = gc.get_freeze_count()
        parse_lsys("axiom: F;\n", "gc.lsys")
        assert gc.get_freeze_count() > frozen // 2 and gc.isenabled()  # (not unfrozen: a few frozen objects die)
        del keep
    finally:
        if frozen_before == 0:
            gc.unfreeze()
        (gc.enable if was else gc.disable)()
