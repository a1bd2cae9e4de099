"""Fuzz test: every `.cell` example and the hierarchical `.lsys` example, mutated many ways, loads, develops a
bounded while and plays to notes, or stops with one of the project's own errors whose message says where.

This extends the parser-level property tests (tests/lang/test_cell_fuzz.py, test_lsys_fuzz.py) from random
text to whole programs run through the engine: model-level mutants (the evolution operators) and token-level
ones (a token deleted, duplicated or swapped, a number made huge, zero, negative or infinite, an instance
nested in itself). Seeded, so every run makes the same cases; the limits keep each case small.
"""

from __future__ import annotations

import random
import re
from collections import Counter
from pathlib import Path

import pytest
from support.paths import REPO

from lsys_studio.errors import LSysError, SourceError
from lsys_studio.evolve import mutate
from lsys_studio.interpret.cell_geom import cell_geometry
from lsys_studio.interpret.select import development_for, perform

GRAMMARS = REPO / "grammars"
CELLS = sorted(GRAMMARS.glob("*.cell"))
HIERARCHICAL = [p for p in sorted(GRAMMARS.glob("*.lsys")) if re.search(r"^\s*lsystem\s", p.read_text(), re.M)]
BEATS = 3.0
LIMITS = {"cell": {"pool_limit": 300, "max_cells": 1200, "timestep": 0.25},
          "lsys": {"size_limit": 3000, "steps": 6}}
SMALLER = {"cell_reaction_diffusion.cell": ("(128, 128)", "(8, 8)")}  # within the limits above, so it grows
CASES_PER_FILE = 36  # token-level mutants of each example (model-level ones a quarter, nested an eighth): 220
# took 9 min on 2 busy cores and one example alone passed the 300 s timeout (the worker killed)

_TOKEN = re.compile(r"\d+\.\d*(?:[eE][-+]?\d+)?|\.\d+|\d+(?:[eE][-+]?\d+)?|[A-Za-z_][A-Za-z_0-9]*|::|->|&&|\|\||"
                    r"[<>!=]=|//[^\n]*|/\*.*?\*/|\s+|.", re.S)
_NUMBERS = ["0", "-1", "-3", "0.0", "1e9", "-1e9", "1e400", "1e-300", "1/0", "0/0", "2^64", "99999999", "0.5",
            "(-1)^0.5", "irandom(-5, 5)"]
_FRAGMENTS = ["(", ")", "{", "}", "[", "]", ";", ",", "->", "me", "::", "=", "rate", "pool grid(0, 3);",
              "pool limit(-1);", "pool limit(1e12);", "pool spatial(0);", "set rate = 1e9;", "set rate = 0;",
              "set timestep = 0;", "set steps = -2;", "rules: : TRUE : -> ;"]


def _tokens(text: str) -> list[str]:
    return _TOKEN.findall(text)


def _token_mutant(text: str, rng: random.Random) -> str:
    """One to three token-level edits of ``text``."""
    toks = _tokens(text)
    words = [i for i, t in enumerate(toks) if t.strip() and not t.startswith("/")]
    names = sorted({t for t in toks if t[:1].isalpha() or t[:1] == "_"})
    for _ in range(rng.randint(1, 3)):
        i = rng.choice(words)
        kind = rng.randrange(7)
        if kind == 0:
            toks[i] = ""
        elif kind == 1:
            toks[i] = toks[i] + " " + toks[i]
        elif kind == 2:
            j = rng.choice(words)
            toks[i], toks[j] = toks[j], toks[i]
        elif kind == 3:
            nums = [k for k in words if toks[k][:1].isdigit()] or words
            toks[rng.choice(nums)] = rng.choice(_NUMBERS)
        elif kind == 4:
            toks[i] = rng.choice(names)
        elif kind == 5:
            toks[i] = toks[i] + " " + rng.choice(_FRAGMENTS)
        else:
            toks[i] = toks[i] + " " + rng.choice(names) + "(" + rng.choice(_NUMBERS) + ")"
    return "".join(toks)


def _nested_mutant(text: str, rng: random.Random) -> str:
    """A hierarchical program whose block (or cell system) holds an instance of itself, or another block."""
    blocks = re.findall(r"^\s*(?:lsystem|system)\s+([A-Za-z_]\w*)\s*(\([^)]*\))?", text, re.M)
    if not blocks:
        return text
    name, params = rng.choice(blocks)
    other, _ = rng.choice(blocks)
    nparams = params.count(",") + 1 if params and params.strip("() ") else 0
    call = f"{other}({', '.join(rng.choice(['1', 'k + 1', '0']) for _ in range(nparams))})" if nparams else other
    call = call.replace("k + 1", "1") if "(k" not in (params or "") else call
    at = text.find("axiom:", text.find(name)) if rng.random() < 0.5 else text.find("->", text.find(name))
    if at < 0:
        return text
    at += 6 if text.startswith("axiom:", at) else 2
    return text[:at] + " " + call + " " + text[at:]


def _run(text: str, kind: str, name: str) -> str:
    """How the case ended: "parse" or "develop" (our error, checked), or "ok" (it played)."""
    stage = "parse"
    try:
        model = _parse(text, kind, name)
        stage = "develop"
        dev = development_for(model, beats=BEATS, **LIMITS[kind])
        perform(dev, beats=BEATS)
        if kind == "cell":
            cell_geometry(dev)
    except LSysError as exc:
        _check_message(exc, name)
        return stage
    return "ok"


def _parse(text: str, kind: str, name: str):
    if kind == "cell":
        from lsys_studio.lang.cell_parser import parse_cell

        return parse_cell(text, name, GRAMMARS)
    from lsys_studio.lang.lsys_parser import parse_lsys

    return parse_lsys(text, name, GRAMMARS)


def _check_message(exc: LSysError, name: str) -> None:
    """Our error, and its message says where: ``file:line:col`` for a program's problems."""
    if isinstance(exc, SourceError):
        for d in exc.diagnostics:
            assert d.file == name and d.line >= 1 and d.column >= 1, f"{type(exc).__name__} without a place: {exc}"
        assert str(exc).startswith(f"{name}:{exc.line}:{exc.column}: "), str(exc)
        return
    pytest.fail(f"{type(exc).__name__} is not a located program error: {exc}")


def _cases(path: Path):
    text = path.read_text()
    if path.name in SMALLER:
        text = text.replace(*SMALLER[path.name])
    kind = "cell" if path.suffix == ".cell" else "lsys"
    rng = random.Random(f"{path.name}-2025")
    for _ in range(CASES_PER_FILE):
        yield _token_mutant(text, rng)
    for _ in range(CASES_PER_FILE // 8):
        yield _nested_mutant(text, rng)
    parent = _parse(text, kind, path.name)
    from lsys_studio.evolve.population import genotype_text

    for _ in range(CASES_PER_FILE // 4):
        child = parent
        for _ in range(rng.randint(1, 3)):
            child = mutate(child, rng).model
        yield genotype_text(child)


@pytest.mark.parametrize("path", CELLS + HIERARCHICAL, ids=lambda p: p.name)
def test_mutated_examples_develop_or_stop_with_a_located_error_of_our_own(path):
    kind = "cell" if path.suffix == ".cell" else "lsys"
    ends = Counter()
    for text in _cases(path):
        try:
            ends[_run(text, kind, path.name)] += 1
        except Exception as exc:  # the test's point: nothing else may come out
            raise AssertionError(f"{type(exc).__name__}: {exc}\n--- program\n{text}") from exc
    print(path.name, dict(ends))
    assert ends["ok"] >= sum(ends.values()) / 6, "too few mutants get as far as playing: the fuzz would test little"
