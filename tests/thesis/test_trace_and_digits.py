"""``trace`` shows rate-driven values as they are at each printed time (the same values the controller
stream sends), and ``derive --digits N`` prints numbers to N significant digits, as the thesis prints (5.8)."""

from __future__ import annotations

from pathlib import Path

import pytest

import lsys_studio
from lsys_studio.cli import main
from lsys_studio.develop.engines import derive
from lsys_studio.interpret.cell_music import cell_development
from lsys_studio.interpret.select import perform
from lsys_studio.music.events import ControlChange

GRAMMARS = Path(__file__).resolve().parents[2] / "grammars"


def trace_values(capsys, every: float, steps: int) -> list[tuple[float, str, float]]:
    """(time, state, x) of each line ``lsys-studio trace cell_oscillator.cell --times`` prints."""
    assert main(["trace", str(GRAMMARS / "cell_oscillator.cell"), "--times", "--every", str(every),
                 "-n", str(steps)]) == 0
    out = []
    for line in capsys.readouterr().out.splitlines():
        t, cell = line.split("\t")
        name, x = cell.removeprefix("osc::").rstrip(")").split("(")
        out.append((float(t), name, float(x)))
    return out


def test_trace_prints_the_oscillators_value_at_each_time_not_at_the_segment_start(capsys):
    lines = trace_values(capsys, 0.1, 20)
    falling = [x for t, name, x in lines if 1.05 < t < 1.75]
    assert [name for t, name, _x in lines if 1.05 < t < 1.75] == ["b_state"] * 7
    assert falling == pytest.approx([0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2], abs=1e-6)


def test_trace_agrees_with_the_controller_stream_at_every_printed_time(capsys):
    """cc(1, x) sends round(127 x); on the controller grid (1/32 beat) the trace must print the same x."""
    lines = trace_values(capsys, 0.125, 32)  # 0 ... 3.875 beats, every time on the 1/32 grid
    perf = perform(cell_development(lsys_studio.load(GRAMMARS / "cell_oscillator.cell"), beats=4), beats=4)
    sent: dict[float, int] = {}
    for e in perf.events:
        if isinstance(e, ControlChange) and e.controller == 1:
            sent[e.start_beats] = e.value  # the last value sent at each time wins
    compared = 0
    for t, _name, x in lines:
        at = [s for s in sent if abs(s - t) < 1e-6]
        if not at:  # the stream sends nothing at the whole-beat segment boundaries (1.0, 2.0, 3.0)
            continue
        assert sent[at[-1]] == round(127 * x), (t, x, sent[at[-1]])
        compared += 1
    assert compared >= 24, "most printed times carry a controller message of their own"
    assert len({round(x, 3) for _t, _n, x in lines}) > 8, "the value moves between printed lines"


def test_derive_prints_six_significant_digits_by_default_and_more_when_asked(capsys):
    newton = GRAMMARS / "eq_5_7_newton.lsys"
    assert main(["derive", str(newton), "-n", "2"]) == 0
    assert capsys.readouterr().out == "A(1.41667,2)\n"
    assert main(["derive", str(newton), "-n", "2", "--digits", "7"]) == 0
    assert capsys.readouterr().out == "A(1.416667,2)\n"  # (5.8) as the thesis prints it
    assert main(["derive", str(newton), "-n", "3", "--all", "--digits", "12"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "A(1.41421568627,2)"


def test_the_api_takes_the_same_digits():
    word = derive(lsys_studio.load(GRAMMARS / "eq_5_7_newton.lsys"), 2)
    assert str(word) == word.text() == "A(1.41667,2)"
    assert word.text(digits=7) == "A(1.416667,2)"
    assert word[0].text(3) == "A(1.42,2)"


def test_timed_words_take_digits_too(capsys):
    assert main(["derive", str(GRAMMARS / "timed_8_3.lsys"), "--time", str(1 / 3), "--digits", "3"]) == 0
    assert "0.333" in capsys.readouterr().out


@pytest.mark.parametrize("bad", ["0", "18", "-2"])
def test_digits_out_of_range_is_a_usage_error(capsys, bad):
    assert main(["derive", str(GRAMMARS / "eq_5_7_newton.lsys"), "--digits", bad]) == 2
    assert "--digits must be a whole number from 1 to 17" in capsys.readouterr().err
