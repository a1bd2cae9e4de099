"""Thesis 8.6: sampled at any times, incremental development (8.5.2) gives the word D(axiom, t) of 8.2.

Random timed systems (parametric conditions, stochastic choices, birth ages, untimed modules, modules that
never die) are sampled at random increasing times with random gaps, tiny or large, some landing exactly
on rewrite instants; at every sample the incremental word equals the one computed from the axiom.
"""

from __future__ import annotations

import math

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import lsys_studio
from lsys_studio.develop.engines import timed_system
from lsys_studio.errors import GrowthLimitError

BETAS = [0.25, 0.5, 0.75, 1.0, 1.5, 1 / 3]
TIMED = ["A", "B", "C"]
PARAM = ["x + 1", "-x", "x * 0.5", "x - 2", "7"]


@st.composite
def timed_programs(draw):
    betas = {s: draw(st.sampled_from(BETAS)) for s in TIMED}
    lines = []

    def successor():
        mods = []
        for _ in range(draw(st.sampled_from([1, 1, 2, 2, 0]))):
            sym = draw(st.sampled_from([*TIMED, "U", "F"]))
            arg = draw(st.sampled_from(PARAM))
            if sym in TIMED:
                alpha = draw(st.sampled_from([0, 0.25, 0.5])) * betas[sym]
                mods.append(f"({sym}({arg}), {alpha!r})")
            else:
                mods.append(f"{sym}({arg})")
        return " ".join(mods)

    for s in TIMED:
        kind = draw(st.sampled_from(["plain", "condition", "stochastic", "random"]))
        head = f"({s}(x), {betas[s]!r})"
        if kind == "plain":
            lines.append(f"{head} -> {successor()};")
        elif kind == "condition":
            k = draw(st.integers(-2, 3))
            lines.append(f"{head} : x > {k} -> {successor()};")
            if draw(st.integers(0, 3)):  # else: a module failing the condition dies at its terminal age
                lines.append(f"{head} : x <= {k} -> {successor()};")
        elif kind == "stochastic":
            lines.append(f"{head} -> {successor()} : 0.3;")
            lines.append(f"{head} -> {successor()} : 0.7;")
        else:
            lines.append(f"{head} -> ({s}(random(0, 5)), 0) {successor()};")
    lines.append(draw(st.sampled_from(["U(x) -> U(x + 1);", "U(x) : x > 3 -> (A(x), 0);", "U(x) -> ;"])))
    axiom = []
    for _ in range(draw(st.integers(1, 3))):
        s = draw(st.sampled_from([*TIMED, "U"]))
        axiom.append(f"({s}({draw(st.integers(-2, 4))}), {draw(st.sampled_from([0, 0.25])) * betas.get(s, 1)!r})"
                     if s in TIMED else f"U({draw(st.integers(0, 4))})")
    return f"seed {draw(st.integers(1, 1000))};\naxiom: {' '.join(axiom)};\n" + "\n".join(lines) + "\n"


@st.composite
def sample_times(draw):
    times, t = [], 0.0
    for _ in range(draw(st.integers(1, 12))):
        gap = draw(st.one_of(st.floats(1e-6, 0.05), st.floats(0.05, 2.0), st.sampled_from([0.25, 1 / 3, 1.0])))
        t += gap
        if draw(st.booleans()):
            t = round(t * 4) / 4 or t  # land on a rewrite instant of the quarter grid
        if times and t <= times[-1]:
            continue
        times.append(t)
    return [x for x in times if x <= 6.0]


def _same(a, b) -> bool:
    ma, mb = a.modules(), b.modules()
    if [m.name for m in ma] != [m.name for m in mb]:
        return False
    for x, y in zip(ma, mb, strict=True):
        if not math.isclose(x.age, y.age, abs_tol=1e-9) or (x.params is None) != (y.params is None):
            return False
        if x.params and not all(math.isclose(p, q, rel_tol=1e-12, abs_tol=1e-12)
                                for p, q in zip(x.params, y.params, strict=True)):
            return False
    return True


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(timed_programs(), sample_times())
def test_incremental_development_equals_the_derivation_function_at_every_sample(text, times):
    system = timed_system(lsys_studio.load(text), size_limit=4000)
    try:
        reference = [system.word_at(t) for t in times]
    except GrowthLimitError:
        assume(False)
    state = system.state()
    for t, expected in zip(times, reference, strict=True):
        state.advance(t)
        got = state.word()
        assert _same(got, expected), f"at t={t}:\n incremental {got}\n from axiom  {expected}\n{text}"
    assert str(state.word()) == str(reference[-1])


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(timed_programs(), sample_times(), sample_times())
def test_two_sampling_schedules_reach_the_same_word(text, times_a, times_b):
    system = timed_system(lsys_studio.load(text), size_limit=4000)
    end = 6.0
    words = []
    for times in (times_a, times_b):
        state = system.state()
        try:
            for t in [*times, end]:
                state.advance(t)
        except GrowthLimitError:
            assume(False)
        words.append(state.word())
    assert _same(words[0], words[1])


def _births(system, times):
    state = system.state()
    out = []
    for t in times:
        out += state.advance(t)
    return out


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(timed_programs(), sample_times())
def test_births_come_out_in_one_order_whatever_the_sampling(text, times):
    # Simultaneous births (one instant) used to come out in an order that depended on how the passes fell.
    system = timed_system(lsys_studio.load(text), size_limit=4000)
    end = 6.0
    try:
        whole = _births(system, [end])
    except GrowthLimitError:
        assume(False)
    assert _births(system, [*times, end]) == whole, text
    assert [b.time for b in whole] == sorted(b.time for b in whole)


@settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))
@given(timed_programs())
def test_births_of_an_instant_are_in_the_order_of_the_word_just_after_it(text):
    # The oracle is D(axiom, t) (a depth-first expansion, in word order by construction), just after each
    # instant: the modules born then and still alive are exactly the births, in the same order. (The untimed
    # U is left out: one rewritten at the step of its birth is gone, one whose condition fails lives on.)
    system = timed_system(lsys_studio.load(text), size_limit=4000)
    try:
        births = _births(system, [4.0])
    except GrowthLimitError:
        assume(False)
    after = 2e-9
    instants = sorted({b.time for b in births})
    assume(len(births) > len(instants))  # some instant has more than one birth
    for t in instants:
        born = [(b.name, b.params) for b in births if b.time == t and b.death > t + after and b.name != "U"]
        word = system.word_at(t + after).modules()
        expected = [(m.name, m.params) for m in word if m.name != "U" and m.birth == t]
        assert [n for n, _p in born] == [n for n, _p in expected], f"at t={t}\n{text}"
        for (_n, p), (_m, q) in zip(born, expected, strict=True):
            assert (p is None) == (q is None) and (p is None or all(
                math.isclose(x, y, rel_tol=1e-12, abs_tol=1e-12) for x, y in zip(p, q, strict=True)))
        assert [b.order for b in births if b.time == t] == list(range(sum(b.time == t for b in births)))
