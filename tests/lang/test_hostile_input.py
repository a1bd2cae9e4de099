"""Issue 20 §4-5: tiny or careless program texts that cost unbounded time or memory, or ended in a
traceback, now stop with a located error; each test failed on the main branch before the fix."""

from __future__ import annotations

import os
import time

import pytest

from lsys_studio.cli import main
from lsys_studio.errors import SourceError
from lsys_studio.lang.cell_parser import parse_cell
from lsys_studio.lang.loader import load
from lsys_studio.lang.lsys_parser import parse_lsys


def macro_bomb(k: int) -> str:
    """``A_k`` doubles at every level: 2^k copies of F from a few hundred bytes."""
    return "\n".join(["#define A0 F", *(f"#define A{i} A{i - 1} A{i - 1}" for i in range(1, k + 1)),
                      f"axiom: A{k};"]) + "\n"


@pytest.mark.parametrize("k", [20, 28])
def test_a_macro_bomb_stops_at_the_use_with_a_located_error(k):
    started = time.monotonic()
    with pytest.raises(SourceError) as err:
        parse_lsys(macro_bomb(k), "bomb.lsys")
    assert time.monotonic() - started < 5
    d = err.value.first
    assert (d.line, d.column, d.length) == (k + 2, 8, len(f"A{k}"))
    assert f"macro 'A{k}' expands to too much text" in d.message and "100,000 characters" in d.message


def test_macros_within_the_budget_still_expand():
    model = parse_lsys(macro_bomb(10), "m.lsys")
    assert len(model.axiom) == 2 ** 10


@pytest.mark.parametrize("op", ["-", "!", "+"])
def test_a_long_unary_chain_is_a_located_error_not_a_recursion_error(op):
    text = "axiom: A(" + op * 990 + "1);\n"
    with pytest.raises(SourceError) as err:
        parse_lsys(text, "u.lsys")
    d = err.value.first
    assert d.line == 1 and "expression nested too deeply (more than 256" in d.message


def test_a_power_chain_and_a_993_term_setting_are_located_errors():
    for text in ("axiom: A(" + "^".join(["2"] * 990) + ");\n",
                 "set k = " + "+".join(["1"] * 993) + ";\naxiom: C;\n"):
        with pytest.raises(SourceError, match="expression nested too deeply"):
            parse_lsys(text, "c.lsys")


def test_496_nested_systems_are_a_located_error():
    s = "system s0 { module a { } } a;"
    for i in range(1, 496):
        s = f"system s{i} {{ {s} }} a;"
    with pytest.raises(SourceError) as err:
        parse_cell(s, "n.cell")
    assert "nesting deeper than 128 levels of '(', '[' or '{'" in err.value.first.message
    assert err.value.first.column > 1


def test_a_utf8_byte_order_mark_is_not_part_of_the_program(tmp_path):
    f = tmp_path / "bom.lsys"
    f.write_text("axiom: C E G;\n", encoding="utf-8-sig")
    assert [m.name for m in load(f).axiom] == ["C", "E", "G"]
    assert main(["check", str(f)]) == 0


def test_a_megabyte_file_missing_one_semicolon_is_answered_quickly_with_a_short_message(tmp_path, capsys):
    filler = [f"// a comment line {i} that pads the file out to a megabyte ........................." for i in
              range(12_000)]
    f = tmp_path / "big.lsys"
    f.write_text("\n".join(["axiom: A;", *filler[:6000], "A -> B C", *filler[6000:], "B -> C;"]) + "\n")
    assert f.stat().st_size > 1_000_000
    started = time.monotonic()
    assert main(["check", str(f)]) == 1
    assert time.monotonic() - started < 15
    err = capsys.readouterr().err
    assert ":6002:" in err and "';'" in err


def test_a_long_line_gives_a_short_message(tmp_path, capsys):
    f = tmp_path / "line.lsys"
    f.write_text("axiom: A(" + "-" * 20_000 + "1);\n")  # main printed the whole line, twice the caret's width
    assert main(["check", str(f)]) == 1
    err = capsys.readouterr().err
    assert "expression nested too deeply" in err and len(err) < 1000


def test_a_fifo_as_a_program_is_refused_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "p.lsys"
    os.mkfifo(fifo)
    assert main(["check", str(fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err


# ------------------------------------------------------------------ cell settings and pools

@pytest.mark.parametrize("key, value", [("resolution", "1e-300"), ("resolution", "1e-7"), ("control", "1e-300"),
                                        ("timestep", "1e-9")])
def test_cell_spacing_settings_have_a_lower_bound(key, value):
    text = f"set {key} = {value};\nsystem grow {{ module a {{ rules: : age > timestep : -> a a; }} }} a;\n"
    with pytest.raises(SourceError) as err:
        parse_cell(text, "s.cell")
    d = err.value.first
    assert (d.line, d.column) == (1, len(f"set {key} = ") + 1) and "at least 1/1024 beat" in d.message


def test_the_finest_spacing_allowed_still_parses():
    parse_cell("set resolution = 1/1024;\nset control = 1/1024;\nset timestep = 1/1024;\n"
               "system grow { module a { } } a;\n", "ok.cell")


def test_check_refuses_a_negative_pool_limit_as_trace_does(tmp_path, capsys):
    f = tmp_path / "neg.cell"
    f.write_text("pool limit(-1);\nsystem grow { module a { rules: : age > timestep : -> a a; } } a;\n")
    assert main(["check", str(f)]) == 1
    err = capsys.readouterr().err
    assert "neg.cell:1:1: error: the pool limit of the top level must be 0 cells or more" in err


def test_check_refuses_a_grid_larger_than_its_limit_as_trace_does(tmp_path, capsys):
    f = tmp_path / "grid.cell"
    f.write_text("system g() { pool grid(1e9, 1e9); module R() { } } R();\n")
    assert main(["check", str(f)]) == 1
    assert "grid.cell:1:14: error: the grid pool of system 'g' would have" in capsys.readouterr().err
    f.write_text("pool limit(500000);\nsystem g() { pool grid(1000, 1000); module R() { } } R();\n")
    assert main(["check", str(f)]) == 1
    assert "the world's 400000 cells" in capsys.readouterr().err
    f.write_text("system g() { pool grid(100, 100); module R() { } } R();\n")
    assert main(["check", str(f)]) == 0


# ------------------------------------------------------------------ data()

def _data_program(tmp_path, name: str, line: int = 1) -> str:
    prog = tmp_path / "d.lsys"
    prog.write_text(f'axiom: A(data("{name}", {line}));\n')
    return str(prog)


def test_data_on_a_fifo_is_a_located_error_not_a_hang(tmp_path, capsys):
    os.mkfifo(tmp_path / "pipe")
    assert main(["derive", _data_program(tmp_path, "pipe"), "-n", "0"]) == 1
    assert "d.lsys:1:10: error: data(): 'pipe' is not a regular file" in capsys.readouterr().err


def test_data_refuses_a_huge_sparse_file_before_reading_it(tmp_path, capsys):
    with open(tmp_path / "sparse.dat", "wb") as f:
        f.truncate(3 * 1024 ** 3)
    assert main(["derive", _data_program(tmp_path, "sparse.dat"), "-n", "0"]) == 1
    assert "a data file may hold at most 16,777,216" in capsys.readouterr().err


def test_data_reads_only_as_far_as_the_line_asked_for(tmp_path):
    from lsys_studio.lang.functions import Env

    (tmp_path / "nums.txt").write_text("\n".join(str(k) for k in range(1, 1_000_001)) + "\n")  # ~6.9 MB
    env = Env(folder=tmp_path)
    assert env.data("nums.txt", 3) == 3.0
    assert len(env._data[str((tmp_path / "nums.txt").resolve())]) < 20_000  # one 64 KB chunk, not the file
    assert env.data("nums.txt", 1_000_000) == 1_000_000.0
    assert env.data("nums.txt", 17) == 17.0
    with pytest.raises(Exception, match="has 1000000 lines, no line 1000001"):
        env.data("nums.txt", 1_000_001)
