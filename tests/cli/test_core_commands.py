"""``lsys-studio check`` and ``derive`` as a user runs them: output text and exit codes."""

import subprocess
import sys

from support.paths import REPO

GRAMMARS = REPO / "grammars"


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "lsys_studio.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def test_check_prints_ok_for_each_good_file():
    r = run("check", str(GRAMMARS / "eq_5_1_d0l.lsys"), str(GRAMMARS / "eq_11_2_melody.lsys"))
    assert r.returncode == 0
    assert r.stdout.splitlines() == [f"{GRAMMARS / 'eq_5_1_d0l.lsys'}: ok", f"{GRAMMARS / 'eq_11_2_melody.lsys'}: ok"]


def test_check_reports_file_line_column_and_caret_with_exit_code_1(tmp_path):
    bad = tmp_path / "bad.lsys"
    bad.write_text("axiom: F;\nF -> F F +\nG -> x;\n")
    r = run("check", str(bad))
    assert r.returncode == 1
    assert r.stderr.splitlines() == [f"{bad}:2:11: error: missing ';' at the end of the statement",
                                     "    F -> F F +", "              ^"]


def test_bad_usage_exits_with_2():
    assert run("derive").returncode == 2
    r = run("derive", "no-such-file.lsys")
    assert r.returncode == 2 and "no such file: no-such-file.lsys" in r.stderr
    assert run("check").returncode == 2


def test_derive_prints_mu_n_in_canonical_text():
    r = run("derive", str(GRAMMARS / "eq_5_1_d0l.lsys"), "-n", "1")
    assert r.returncode == 0
    assert r.stdout == "F F R [ R F L F L F ] L [ L F R F R F ]\n"


def test_derive_all_prints_every_word_one_per_line():
    r = run("derive", str(GRAMMARS / "eq_11_2_melody.lsys"), "-n", "5", "--all")
    assert r.stdout.splitlines() == ["C", "E", "C G C", "E E", "C G C C G C", "E E E E"]


def test_derive_seed_option_overrides_and_repeats():
    f = str(GRAMMARS / "markov_11_5_3.lsys")
    a = run("derive", f, "-n", "40", "--all", "--seed", "9").stdout
    b = run("derive", f, "-n", "40", "--all", "--seed", "9").stdout
    c = run("derive", f, "-n", "40", "--all", "--seed", "10").stdout
    assert a == b != c


def test_derive_growth_limit_is_a_clear_error(tmp_path):
    r = run("derive", str(GRAMMARS / "eq_5_1_d0l.lsys"), "-n", "12", "--max-modules", "5000")
    assert r.returncode == 1
    assert "more than the limit of 5,000" in r.stderr


def test_derive_time_prints_the_timed_word_with_ages_table_8_1():
    f = str(GRAMMARS / "timed_8_3.lsys")
    assert run("derive", f, "--time", "0.5").stdout == "(A(1), 0.5)\n"
    assert run("derive", f, "--time", "1.5").stdout == "(A(-1), 0.5) (B(1), 0.5)\n"
    assert run("derive", f, "--time", "2.5").stdout == "(B(-1), 0.5) (A(1), 0.5) (A(1), 0.5)\n"
    assert run("derive", f, "--time", "1", "-n", "2").returncode == 2
