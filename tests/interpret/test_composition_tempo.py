"""A tempo a MIDI file cannot hold (``set bpm``) is refused at the statement in force, with the range."""

import pytest

from lsys_studio.errors import SourceError
from lsys_studio.interpret.select import development_for
from lsys_studio.lang import parse_lsys

TEXT = """// set bpm = 5;
lsystem m {
    set bpm = 20;
    axiom: C;
}
#define FAST 1e9
set bpm = 100;  set bpm = FAST;
axiom: C m;
"""


def test_bad_tempo_points_at_the_set_bpm_in_force():
    with pytest.raises(SourceError) as caught:
        development_for(parse_lsys(TEXT, "fast.lsys"))
    d = caught.value.first
    # not the commented one, not the block's, not the first top-level one: the last, through its macro
    assert (d.file, d.line, d.column, d.length) == ("fast.lsys", 7, 17, len("set bpm = FAST;"))
    assert d.message == "set bpm = 1e+09: the tempo must be between 3.6 and 1000 beats per minute"
    assert str(caught.value).startswith("fast.lsys:7:17: error: set bpm = 1e+09")


@pytest.mark.parametrize("bpm", ["3.5", "0", "-120", "1000.5"])
def test_tempi_outside_the_range_are_refused_and_the_ends_accepted(bpm):
    with pytest.raises(SourceError, match="between 3.6 and 1000"):
        development_for(parse_lsys(f"set bpm = {bpm};\naxiom: C;\n"))
    for ok in ("3.6", "1000"):
        assert development_for(parse_lsys(f"set bpm = {ok};\naxiom: C;\n")).bpm == float(ok)
