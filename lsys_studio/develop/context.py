"""Polyphonic and temporal context (thesis 11.6.3, Table 11-1): productions that match the music.

A predecessor may match the chord sounding now ``(C E G) -> (G B D);``, what was played just before
``C E | G -> D;`` or both ``(C E) | (G C) -> D (C E);``.

**What sounds.** A word is read as the player reads it, left to right. The *events* are: an upper-case
note name (or a symbol made ``equiv`` to one, e.g. a drum ``K`` equivalent to ``C2``), a ``.`` (a note of
unknown, relative pitch), a rest ``,``, and a chord group ``( ... )`` (its notes at once, one event).
Lower-case notes only set the pitch, so they sound nothing; other modules are transparent. Matching is on
the written notes, so ``c (. + + + . + + + .)`` does not match ``(C E G)`` although it sounds the same
(as the thesis says). A pattern note without a register matches that pitch class in any register
(``C`` matches ``C4`` and ``B#3``); with a register it needs that register written. A chord matches the
same notes in any order.

**What "before" means.** When every derivation word is played in turn (``interpret all``, the
concatenation of 11.5.2), the events before a module are those of all earlier words followed by those of
the current word to its left: context crosses from one word to the next, so themes propagate through
the whole composition. With ``interpret final`` only the current word counts. Under timed development
(:mod:`lsys_studio.develop.timed`) nothing is concatenated: the events before a module are the onsets
(notes born at the same instant form one chord) that happened before the module was born.

**Call and response.** A program that binds ``live NAME = notes();`` (thesis 11.8,
:mod:`lsys_studio.music.live`) takes the notes a musician plays on the live input as what was played before
each step: the events before a module are the word's own to its left, preceded by the notes played before the
beat the step starts at (onsets within 1/8 beat are one chord), not the earlier words'. So productions
answer what is played. Offline nothing has been played.

**Intervals.** ``set context_intervals = 1;`` matches by intervals instead: the pattern may be transposed
by any number of semitones (pitch classes; registers ignored), and the successor's notes are transposed by
the same amount, so a transposed theme still matches and answers in its own key.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections import deque
from collections.abc import Iterator, Sequence

from lsys_studio.develop.budget import CONTEXT_MODULE_COST, WorkBudget, bounded
from lsys_studio.develop.discrete import _diag, compile_lsystem
from lsys_studio.develop.provenance import Trace
from lsys_studio.develop.word import Module, Word
from lsys_studio.errors import EvaluationError, GrowthLimitError
from lsys_studio.lang.expr import evaluate
from lsys_studio.lang.functions import RUNTIME_ERRORS
from lsys_studio.lang.lsystem_model import LSystem, ModuleTemplate, Production
from lsys_studio.music.theory import LETTER_PC, REST, UNKNOWN, parse_note_name, pitch_class_name, sound_token

__all__ = ["ContextLSystem", "ContextWord", "compile_with_context", "sound_token", "word_events", "match_events",
           "transpose_name", "REST", "UNKNOWN", "INTERVALS_SETTING"]

INTERVALS_SETTING = "context_intervals"
_MARK = "\x00|"  # separates each module's successor in the rewritten word (ignored by '<' '>' context)
_EXTRA = "\x00names"  # carries names only music-context successors produce into the alphabet


def _pitched(t) -> bool:
    return t[0] == "note" and t[1] is not None


def _token_matches(pat, tok, shift: int) -> bool:
    if pat[0] == "rest" or tok[0] == "rest":
        return pat == tok
    if pat[1] is None or tok[1] is None:  # '.' matches nothing but another '.' of the pattern
        return pat[1] is None and tok[1] is None
    if len(pat) > 3:  # the pattern names a symbol equivalent to a note: that symbol only
        return shift == 0 and len(tok) > 3 and tok[3] == pat[3]
    if (pat[1] + shift) % 12 != tok[1]:
        return False
    return shift != 0 or pat[2] is None or pat[2] == tok[2]


def _event_matches(pat: tuple, ev: tuple, shift: int) -> bool:
    if len(pat) != len(ev):
        return False
    free = list(ev)
    for p in sorted(pat, key=lambda t: not _pitched(t) or t[2] is None):  # registered notes claim first
        for k, t in enumerate(free):
            if _token_matches(p, t, shift):
                del free[k]
                break
        else:
            return False
    return True


def match_events(pattern: Sequence[tuple], actual: Sequence[tuple], intervals: bool = False) -> int | None:
    """The transposition (0 unless ``intervals``) under which ``actual`` events match ``pattern``, or None.

    Both are sequences of events, each a tuple of tokens; ``actual`` must be as long as ``pattern``.
    """
    if len(pattern) != len(actual):
        return None
    shifts = [0]
    if intervals:
        first = next(((p, e) for p, e in zip(pattern, actual, strict=True) if any(map(_pitched, p))), None)
        if first is not None:
            pc = next(t[1] for t in first[0] if _pitched(t))
            shifts = sorted({(t[1] - pc) % 12 for t in first[1] if _pitched(t)})
    for shift in shifts:
        if all(_event_matches(p, e, shift) for p, e in zip(pattern, actual, strict=True)):
            return shift
    return None


def transpose_name(name: str, shift: int) -> str:
    """A note name moved up ``shift`` semitones (flats stay flats, case and register kept); others as is."""
    if not shift or name[:1].upper() not in LETTER_PC or not name[:1]:
        return name
    try:
        n = parse_note_name(name)
    except ValueError:
        return name
    pc = (LETTER_PC[n.letter] + n.alter) % 12
    up = shift if shift <= 6 else shift - 12
    new = pitch_class_name(pc + up, prefer_flats="&" in n.accidental)
    if n.register is not None:
        octave = (n.register * 12 + pc + up) // 12
        new += str(max(0, min(9, octave)))
    return new if n.upper else new[0].lower() + new[1:]


def word_events(names: Sequence[str], equivalents: dict[str, str] | None = None):
    """(events, owner, starts): the sounding events of a word (tuples of tokens); for each position the
    index of the event it belongs to (for a silent module: of the first event after it); and where each
    event starts in the word."""
    events: list[tuple] = []
    starts: list[int] = []
    owner = [0] * len(names)
    depth = 0
    chord: list = []
    start = 0
    for i, name in enumerate(names):
        if name == "(":
            if depth == 0:
                chord, start = [], i
            depth += 1
            owner[i] = len(events)
            continue
        if name == ")" and depth:
            depth -= 1
            owner[i] = len(events)
            if depth == 0 and chord:
                events.append(tuple(chord))
                starts.append(start)
                for k in range(start, i + 1):
                    owner[k] = len(events) - 1
            continue
        tok = sound_token(name, equivalents)
        owner[i] = len(events)
        if tok is None:
            continue
        if depth:
            if tok[0] != "rest":
                chord.append(tok)
        else:
            events.append((tok,))
            starts.append(i)
    return events, owner, starts


class ContextWord(Word):
    """A word that remembers the events played before it (the last few, as many as any context needs), so
    a step depends on nothing but the word: snapshots of (word, generator) restart exactly."""

    __slots__ = ("before",)

    def __init__(self, alphabet, codes: str, params=None, before: tuple = ()):
        super().__init__(alphabet, codes, params)
        self.before = before


class _Group:
    """Alternatives of one stochastic choice among music-context productions (same predecessor)."""

    def __init__(self, productions: list[Production], equivalents: dict[str, str]):
        first = productions[0]
        self.first = first
        self.members = productions
        total, self.cumulative = 0.0, []
        for p in productions:
            total += p.weight if p.weight is not None else 1.0
            self.cumulative.append(total)
        self.cumulative[-1] = math.inf
        self.before = tuple(tuple(sound_token(q.name, equivalents) for q in ev) for ev in first.before)
        self.chord = tuple(sound_token(q.name, equivalents) for q in first.chord) if first.chord else None
        self.strict_token = None if first.chord else sound_token(first.strict.name, equivalents)
        self.formals = first.strict.params or ()


class ContextLSystem:
    """An L-system with music-context productions: the ordinary ones rewrite through the core engine, then
    chord-now and played-before productions replace what they match. Same interface as
    :class:`~lsys_studio.develop.discrete.CompiledLSystem` (``derivation``, ``derive``, ``step``)."""

    def __init__(self, model: LSystem, size_limit: int | None = None, work_limit: int | None = None):
        self.work_limit = work_limit  # the derivation budget (develop/budget.py); None: its default
        self.model = model
        self.equivalents = model.equivalents
        self.intervals = bool(model.settings_dict.get(INTERVALS_SETTING, 0))
        self.concatenated = model.interpret != "final"
        music = [p for p in model.productions if p.is_music_context]
        ordinary = tuple(p for p in model.productions if not p.is_music_context)
        extra = [t.name for p in music for t in p.successor]
        if self.intervals:
            extra += [transpose_name(n, k) for n in set(extra) for k in range(1, 12)]
        extra += [q.name for p in music for ev in p.before for q in ev] + [q.name for p in music for q in p.chord]
        extra += [p.strict.name for p in music]
        inner_model = model.with_changes(productions=ordinary, ignore=(*model.ignore, _MARK),
                                         equiv=(*model.equiv, (_EXTRA, tuple(dict.fromkeys(extra)))),
                                         subsystems=())
        limit = size_limit if size_limit is not None else model.size_limit
        self.inner = compile_lsystem(inner_model, 2 * limit + 2)  # ordinary productions only
        self.size_limit = limit
        self.alphabet = self.inner.alphabet
        self.env = self.inner.env
        #: 'live NAME = notes(...)': the notes played on the input are the "played before" context
        self.hears = next((b for b in model.live if b.source == "notes"), None)
        self._mark = self.alphabet.code(_MARK)
        keyed: dict[tuple, list[Production]] = {}
        for p in music:
            keyed.setdefault(p.group_key(), []).append(p)
        self.groups = [_Group(ps, self.equivalents) for ps in keyed.values()]
        self.memory = max((len(g.before) for g in self.groups), default=0)
        # which groups a module can start: chords at '(', notes by pitch class (all, with intervals), others by name
        self._chords = [k for k, g in enumerate(self.groups) if g.chord is not None]
        self._by_name: dict[str, list[int]] = {}
        self._by_pc: dict[int, list[int]] = {}
        for k, g in enumerate(self.groups):
            if g.chord is not None:
                continue
            tok = g.strict_token
            if tok is not None and tok[0] == "note" and tok[1] is not None and len(tok) == 3:
                for pc in (range(12) if self.intervals else (tok[1],)):
                    self._by_pc.setdefault(pc, []).append(k)
            else:
                self._by_name.setdefault(g.first.strict.name, []).append(k)
        self._candidates: dict[str, list[_Group]] = {}

    # ---- development
    def axiom_word(self) -> ContextWord:
        w = self.inner.axiom_word()
        return ContextWord(w.alphabet, w.codes, w.params)

    def derivation(self, n: int, seed: int | None = None) -> Iterator[Word]:
        """Yield mu_0 ... mu_n; "before" carries across words unless the program says ``interpret final``.
        Within the derivation budget (a count of steps beyond it is refused at once)."""
        return bounded(self._derivation(n, seed), WorkBudget(self.model, n, self.work_limit, CONTEXT_MODULE_COST))

    def _derivation(self, n: int, seed: int | None) -> Iterator[Word]:
        gen = self.inner.derivation(0, seed)  # seeds the shared generator
        next(gen)
        gen.close()
        word = self.axiom_word()
        yield word
        for step in range(1, n + 1):
            word = self.step(word, step)
            yield word

    def derive(self, n: int, seed: int | None = None) -> Word:
        return deque(self.derivation(n, seed), maxlen=1)[0]

    def step(self, word: Word, step: int = 0) -> ContextWord:
        """mu_i => mu_(i+1). What was played before ``word`` rides on it (:class:`ContextWord`)."""
        return self._step(word, step, None)

    def step_traced(self, word: Word, step: int = 0) -> tuple[ContextWord, Trace]:
        """:meth:`step` that also says, for each new module, which module of ``word`` and which production
        (None: copied) made it; the same word and random draws as :meth:`step`. A music-context match
        over several modules (a chord) names its first module as the parent."""
        trace = Trace([], [])
        return self._step(word, step, trace), trace

    def _step(self, word: Word, step: int, trace: Trace | None) -> ContextWord:
        names = word.names()
        n = len(names)
        params = word.params if word.params is not None else [None] * n
        events, owner, starts = word_events(names, self.equivalents)
        if self.hears is not None:  # call and response: what the musician played before this step's beat
            live = self.env.live
            history = live.played_events(self.memory, self.hears.channel) if live is not None else []
        else:
            history = list(getattr(word, "before", ())) if self.concatenated else []
        replaced: dict[int, tuple[int, list]] = {}
        i = 0
        while i < n:
            hit = self._match(names, params, events, owner, starts, history, i, step)
            if hit is not None:
                replaced[i] = hit
                i = hit[0] + 1
            else:
                i += 1
        before = tuple((history + events)[-self.memory:]) if self.concatenated and self.memory else ()
        if replaced:
            out = self._assemble(word, params, replaced, step, trace)
        elif trace is not None:
            out, inner = self.inner.step_traced(word, step)
            trace.parents.extend(inner.parents)
            trace.productions.extend(inner.productions)
        else:
            out = self.inner.step(word, step)
        return ContextWord(out.alphabet, out.codes, out.params, before)

    def _groups_for(self, name: str) -> list[_Group]:
        out = self._candidates.get(name)
        if out is None:
            ks = list(self._by_name.get(name, ()))
            if name == "(":
                ks += self._chords
            tok = sound_token(name, self.equivalents)
            if tok is not None and tok[0] == "note" and tok[1] is not None:
                ks += self._by_pc.get(tok[1], ())
            out = self._candidates[name] = [self.groups[k] for k in sorted(set(ks))]
        return out

    def _match(self, names, params, events, owner, starts, history, i, step):
        name = names[i]
        groups = self._groups_for(name)
        if not groups:
            return None
        is_chord = name == "(" and owner[i] < len(events) and starts[owner[i]] == i
        chord_end = _group_end(names, i) if is_chord else None
        for g in groups:
            if g.chord is not None:
                if not is_chord:
                    continue
                ev = events[owner[i]]
                shift = match_events((g.chord,), (ev,), self.intervals)
                end = chord_end
                values: tuple = ()
            else:
                strict = g.first.strict
                p = params[i]
                if strict.arity != (len(p) if p else 0):
                    continue
                tok = g.strict_token
                if tok is not None and name not in ("(", ")"):
                    if owner[i] >= len(events) or starts[owner[i]] != i:  # a note of a chord is not "the note"
                        continue
                    mine = sound_token(name, self.equivalents)
                    if mine is None or match_events(((tok,),), ((mine,),), self.intervals) is None:
                        continue
                elif name != strict.name:
                    continue
                shift, end, values = 0, i, tuple(p or ())
            if shift is None:
                continue
            if g.before:
                k, need = owner[i], len(g.before)
                seq = events[max(0, k - need):k]
                if len(seq) < need:
                    seq = history[len(history) - (need - len(seq)):] + seq if history else seq
                if len(seq) < need:
                    continue
                pattern = list(g.before)
                actual = seq
                if g.chord is not None:
                    pattern.append(g.chord)
                    actual = [*actual, events[owner[i]]]
                elif g.strict_token is not None:
                    pattern.append((g.strict_token,))
                    actual = [*actual, (sound_token(name, self.equivalents),)]
                shift = match_events(pattern, actual, self.intervals)
                if shift is None:
                    continue
            bindings = dict(self.model.settings_dict)
            bindings.update(zip(g.formals, values, strict=False))
            chosen = self._choose(g, bindings, names, params, i, step)
            if chosen is None:
                continue
            return end, self._successor(chosen, bindings, shift, step), chosen
        return None

    def _choose(self, g: _Group, bindings, names, params, i, step) -> Production | None:
        if g.first.condition is not None:
            try:
                ok = evaluate(g.first.condition, bindings, self.env)
            except RUNTIME_ERRORS as exc:
                raise self._eval_error(g.first, exc, names[i], params[i], step) from None
            if not ok:
                return None
        if len(g.members) == 1:
            return g.members[0]
        return g.members[bisect_right(g.cumulative, self.env.rng.random())]

    def _successor(self, prod: Production, bindings, shift: int, step: int) -> list:
        out = []
        for t in prod.successor:
            out.append((transpose_name(t.name, shift) if shift else t.name, self._args(t, prod, bindings, step)))
        return out

    def _args(self, t: ModuleTemplate, prod: Production, bindings, step):
        if t.args is None:
            return None
        try:
            return tuple(float(evaluate(a, bindings, self.env)) for a in t.args)
        except RUNTIME_ERRORS as exc:
            raise self._eval_error(prod, exc, t.name, None, step) from None

    def _assemble(self, word: Word, params, replaced: dict, step: int, trace: Trace | None = None) -> Word:
        """The ordinary productions' step of the whole word (each module's successor kept apart by a mark),
        with each matched range replaced by its music-context successor; ``trace`` gets the origins."""
        n = len(word)
        mark = self._mark
        codes = mark.join(word.codes) + mark
        inter_params = None
        if word.params is not None:
            inter_params = []
            for p in params:
                inter_params.append(p)
                inter_params.append(None)
        marked = Word(self.alphabet, codes, inter_params)
        if trace is None:
            out = self.inner.step(marked, step)
        else:
            out, inner = self.inner.step_traced(marked, step)
            parents, made_by = trace.parents, trace.productions
        chunks = out.codes.split(mark)
        code = self.alphabet.code
        out_codes: list[str] = []
        out_params: list = []
        any_params = out.params is not None
        offset = 0
        skip_to = -1
        for k in range(n):
            chunk = chunks[k]
            if k in replaced:
                end, modules, production = replaced[k]
                skip_to = end
                for name, args in modules:
                    out_codes.append(code(name))
                    out_params.append(args)
                    any_params = any_params or args is not None
                if trace is not None:
                    parents.extend([k] * len(modules))
                    made_by.extend([production] * len(modules))
            elif k > skip_to:
                out_codes.append(chunk)
                if out.params is not None:
                    out_params.extend(out.params[offset:offset + len(chunk)])
                else:
                    out_params.extend([None] * len(chunk))
                if trace is not None:
                    parents.extend([k] * len(chunk))
                    made_by.extend(inner.productions[offset:offset + len(chunk)])
            offset += len(chunk) + 1
        result = Word(self.alphabet, "".join(out_codes), out_params if any_params else None)
        if len(result) > self.size_limit:

            raise GrowthLimitError(_diag(self.model, f"derivation step {step} would make a word of {len(result):,} "
                                         f"modules, more than the limit of {self.size_limit:,}"))
        return result

    def _eval_error(self, prod: Production, exc: Exception, name: str, p, step: int) -> EvaluationError:

        what = "division by zero" if isinstance(exc, ZeroDivisionError) else str(exc)
        return EvaluationError(_diag(self.model, f"{what} (rewriting {Module(name, p)} at derivation step {step})",
                                     prod.line, prod.column))


def _group_end(names: Sequence[str], i: int) -> int:
    depth = 0
    for k in range(i, len(names)):
        if names[k] == "(":
            depth += 1
        elif names[k] == ")":
            depth -= 1
            if depth == 0:
                return k
    return i


def compile_with_context(model: LSystem, size_limit: int | None = None,
                         work_limit: int | None = None) -> ContextLSystem:
    return ContextLSystem(model, size_limit, work_limit)
