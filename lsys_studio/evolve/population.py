"""Populations for interactive evolution (thesis 10.1.4, 10.4, 10.7.3, 11.8): a parent and about 16 mutated
children per generation; the user picks the next parent (or two, to mate), can undo a generation, and saves
any genotype as an ordinary ``.lsys``/``.cell`` file with its lineage.

Children develop in a :class:`~lsys_studio.evolve.offspring.RenderPool`; those that pass the time or size
limit are dropped with the reason (10.3.4). Mutation probabilities and the mutable alphabet psi may be
changed between generations. A seed makes a whole run repeatable: child k of generation g of parent P
is mutated with ``random.Random(f"{seed}:{g}:{P}:{k}")``.
"""

from __future__ import annotations

import json
import random
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path

from lsys_studio.errors import LSysError, UsageError
from lsys_studio.evolve.describe import describe_change
from lsys_studio.evolve.mutant import MutationError
from lsys_studio.evolve.mutate_cell import crossover_cells, mutate_cell
from lsys_studio.evolve.mutate_lsys import crossover_lsystems, mutate_lsystem, program_text
from lsys_studio.evolve.offspring import Phenotype, RenderOptions, RenderPool, RenderTask, parse_task
from lsys_studio.evolve.probabilities import Probabilities
from lsys_studio.export.atomic import atomic_write
from lsys_studio.lang.cell_model import CellProgram
from lsys_studio.lang.loader import load
from lsys_studio.lang.lsystem_model import LSystem

__all__ = ["Genotype", "Child", "Generation", "Population", "DEFAULT_CHILDREN", "PARENT", "mutate", "crossover",
           "kind_of", "genotype_text"]

DEFAULT_CHILDREN = 16  # "usually around 16 mutations per generation" (10.4)
PARENT = -1  # select(PARENT): breed again from the same parent
_SUFFIX = {"lsys": ".lsys", "cell": ".cell"}


def kind_of(model) -> str:
    """"lsys" or "cell": the language a model's genotype is written in."""
    if isinstance(model, LSystem):
        return "lsys"
    if isinstance(model, CellProgram):
        return "cell"
    raise UsageError(f"cannot evolve a {type(model).__name__}")


def mutate(model, rng: random.Random, probabilities: Probabilities | None = None,
           psi: Collection[str] | None = None):
    """A valid mutant of any genotype (``.lsys`` or ``.cell``): a :class:`~.mutate_lsys.Mutant`."""
    if kind_of(model) == "cell":
        return mutate_cell(model, rng, probabilities, psi)
    return mutate_lsystem(model, rng, probabilities, psi)


def genotype_text(model) -> str:
    """The canonical program text of a genotype (what is saved and mutated)."""
    if kind_of(model) == "lsys":
        return program_text(model)
    return model.to_text()


def crossover(a, b, rng: random.Random):
    """A valid child of two genotypes of the same language."""
    if kind_of(a) != kind_of(b):
        raise UsageError("only genotypes of the same language can be mated")
    if kind_of(a) == "cell":
        return crossover_cells(a, b, rng)
    return crossover_lsystems(a, b, rng)


@dataclass(frozen=True)
class Genotype:
    """One individual's program text and where it came from."""

    id: str
    text: str
    kind: str = "lsys"
    generation: int = 0
    parents: tuple[str, ...] = ()
    operations: tuple[str, ...] = ()
    folder: str | None = None  # the germinal program's folder (data() files are read from there)
    changes: tuple[str, ...] = ()  # what the operations did, in musical words (evolve.describe)

    @property
    def file_name(self) -> str:
        return self.id + _SUFFIX[self.kind]

    def model(self):
        """The parsed program."""
        return parse_task(self.task())

    def header(self, seed: int | None = None) -> str:
        """A comment block saying what this genotype is and how it was made (the lineage in the file)."""
        lines = [f"Evolved with LSys Studio (thesis chapter 10): {self.id}, generation {self.generation}"]
        if self.parents:
            lines.append(f"parent {self.parents[0]}" + (f", mated with {self.parents[1]}" if len(self.parents) > 1
                                                         else "") + (f"; seed {seed}" if seed is not None else ""))
        lines.extend(f"  {change}" for change in self.changes or self.operations)
        return "".join(f"// {line.replace(chr(10), ' ')}\n" for line in lines)

    def task(self) -> RenderTask:
        return RenderTask(self.text, self.kind, self.file_name, self.folder)


@dataclass(frozen=True)
class Child:
    """A genotype with what it grew into (``phenotype.ok`` False: dropped, ``reason`` says why)."""

    genotype: Genotype
    phenotype: Phenotype

    @property
    def id(self) -> str:
        return self.genotype.id

    @property
    def ok(self) -> bool:
        return self.phenotype.ok

    @property
    def reason(self) -> str:
        return self.phenotype.reason

    def summary(self) -> str:
        """What it grew into, truly for either language: "12 notes, 16 beats, 40 modules" or "... 3 cells"."""
        p = self.phenotype
        parts = [f"{p.notes} note{'s' if p.notes != 1 else ''}", f"{round(p.beats, 2):g} beats"]
        if p.cells is not None:
            parts.append(f"{p.cells} cell{'s' if p.cells != 1 else ''} at the end")
        elif p.word_length:
            parts.append(f"{p.word_length} modules")
        return ", ".join(parts)


@dataclass(frozen=True)
class Generation:
    """A parent (shown first), its surviving children in birth order, and the dropped ones with reasons."""

    number: int
    parent: Child
    children: tuple[Child, ...]
    dropped: tuple[Child, ...] = ()
    mate: Child | None = None

    def listing(self) -> str:
        """A table of the generation: one line per child, kept or dropped, with what was done to it."""
        head = f"generation {self.number}: parent {self.parent.id}"
        if self.mate is not None:
            head += f" mated with {self.mate.id}"
        head += f"; {len(self.children)} kept, {len(self.dropped)} dropped"
        rows = [head]
        for c in sorted((*self.children, *self.dropped), key=lambda c: c.id):
            p = c.phenotype
            if c.ok:
                what = f"ok       {c.summary()} ({p.seconds:.2f} s)"
            else:
                what = f"dropped  {p.reason}"
            changes = "; ".join(c.genotype.changes or c.genotype.operations)
            rows.append(f"  {c.id}  {what}" + (f"  | {changes}" if changes and c.ok else ""))
        return "\n".join(rows) + "\n"


def _silenced(child: Child, parent: Child) -> Child:
    """A child of a parent that plays, grown silent, is dropped: there is nothing to hear or choose."""
    if child.ok and child.phenotype.notes == 0 and parent.phenotype.notes > 0:
        return Child(child.genotype, Phenotype(False, f"silent: no notes (its parent plays {parent.phenotype.notes})",
                                               child.phenotype.seconds))
    return child


@dataclass
class _Settings:
    children: int
    probabilities: Probabilities
    psi: tuple[str, ...] | None
    seed: int
    options: RenderOptions


class Population:
    """An evolution session. ``breed()`` makes the first generation from the germinal genotype; ``select(i)``,
    ``mate(i, j)`` and ``undo()`` move on or back; ``save(child, folder)`` writes a genotype and its lineage.

    ``probabilities``, ``psi`` and ``options`` are plain attributes: change them at any time and the next
    generation uses them."""

    def __init__(self, germinal, *, children: int = DEFAULT_CHILDREN, probabilities: Probabilities | None = None,
                 psi: Collection[str] | None = None, seed: int = 0, options: RenderOptions | None = None,
                 pool: RenderPool | None = None, workers: int | None = None):
        if children < 1:
            raise UsageError(f"a generation needs at least 1 child, not {children}")
        model = germinal if not isinstance(germinal, (str, Path)) else load(germinal)
        kind = kind_of(model)
        folder = model.folder
        self._folder = str(folder) if folder is not None else None
        self.children = children
        self.probabilities = probabilities or Probabilities()
        self.psi = tuple(psi) if psi is not None else None
        self.seed = int(seed)
        self.options = options or RenderOptions()
        self._pool = pool
        self._own_pool = pool is None
        self._workers = workers
        self.germinal = Genotype("g000", genotype_text(model), kind, 0, (), (), self._folder)
        self.individuals: dict[str, Genotype] = {self.germinal.id: self.germinal}
        self.generations: list[Generation] = []
        self._parent: Child | None = None
        self.source_name = str(model.name)

    # ---- resources
    @property
    def pool(self) -> RenderPool:
        if self._pool is None:
            self._pool = RenderPool(self._workers)
        return self._pool

    def close(self) -> None:
        if self._own_pool and self._pool is not None:
            self._pool.close()
            self._pool = None

    def __enter__(self) -> Population:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- where we are
    @property
    def current(self) -> Generation | None:
        return self.generations[-1] if self.generations else None

    def child(self, index: int) -> Child:
        """Child ``index`` of the current generation (0-based among the kept ones); PARENT for its parent."""
        gen = self.current
        if gen is None:
            raise UsageError("there is no generation yet: breed() first")
        if index == PARENT:
            return gen.parent
        if not 0 <= index < len(gen.children):
            raise UsageError(f"generation {gen.number} has children 0..{len(gen.children) - 1}, not {index}")
        return gen.children[index]

    # ---- moving on
    def breed(self) -> Generation:
        """The first generation (children of the germinal genotype), or more children of the current parent."""
        if self._parent is None:
            self._parent = self._render([self.germinal])[0]
            if not self._parent.ok:
                raise UsageError(f"the germinal genotype does not develop: {self._parent.reason}")
        return self._generation(self._parent)

    def select(self, index: int) -> Generation:
        """Make child ``index`` (or PARENT: the same parent again) the parent of a new generation."""
        chosen = self.child(index)
        self._parent = chosen
        return self._generation(chosen)

    def mate(self, first: int, second: int) -> Generation:
        """A generation whose children are crossovers of two chosen children (10.7.3, 11.8), each mutated."""
        a, b = self.child(first), self.child(second)
        if a.id == b.id:
            raise UsageError("choose two different children to mate")
        self._parent = a
        return self._generation(a, b)

    def undo(self) -> Generation | None:
        """Forget the last generation and go back to the one before (None: back to the germinal genotype)."""
        if not self.generations:
            raise UsageError("nothing to undo")
        popped = self.generations.pop()
        gen = self.current
        self._parent = gen.parent if gen is not None else popped.parent
        return gen

    def _generation(self, parent: Child, mate: Child | None = None) -> Generation:
        number = len(self.generations) + 1
        settings = _Settings(self.children, self.probabilities, self.psi, self.seed, self.options)
        born: list[Genotype] = []
        failed: list[Child] = []
        pa = parent.genotype.model()
        pb = mate.genotype.model() if mate is not None else None
        for k in range(1, settings.children + 1):
            gid = f"g{number:03d}-c{k:02d}"
            rng = random.Random(f"{settings.seed}:{number}:{parent.id}:{mate.id if mate else ''}:{k}")
            parents = (parent.id,) if mate is None else (parent.id, mate.id)
            try:
                if pb is not None:
                    crossed = crossover(pa, pb, rng)
                    mutant = mutate(crossed.model, rng, settings.probabilities, settings.psi)
                    ops = (*crossed.operations, *mutant.operations)
                else:
                    mutant = mutate(pa, rng, settings.probabilities, settings.psi)
                    ops = mutant.operations
            except (MutationError, LSysError) as exc:
                g = Genotype(gid, parent.genotype.text, parent.genotype.kind, number, parents, (), self._folder)
                failed.append(Child(g, Phenotype(False, f"error: {exc}")))
                continue
            born.append(Genotype(gid, mutant.text, parent.genotype.kind, number, parents, ops, self._folder,
                                 describe_change(pa, mutant.model)))
        rendered = [_silenced(c, parent) for c in self._render(born)]
        for c in (*rendered, *failed):
            self.individuals[c.id] = c.genotype
        gen = Generation(number, parent, tuple(c for c in rendered if c.ok),
                         tuple(c for c in (*rendered, *failed) if not c.ok), mate)
        self.generations.append(gen)
        return gen

    def _render(self, genotypes: Sequence[Genotype]) -> list[Child]:
        results = self.pool.map([g.task() for g in genotypes], self.options)
        return [Child(g, r) for g, r in zip(genotypes, results, strict=True)]

    # ---- saving
    def lineage(self, gid: str) -> list[Genotype]:
        """The genotype and all its ancestors back to the germinal one, oldest first."""
        out, todo, seen = [], [gid], set()
        while todo:
            g = self.individuals[todo.pop()]
            if g.id in seen:
                continue
            seen.add(g.id)
            out.append(g)
            todo.extend(g.parents)
        return sorted(out, key=lambda g: (g.generation, g.id))

    def save(self, child: Child | Genotype, folder: str | Path, *, file_name: str | None = None,
             lineage: bool = True) -> Path:
        """Write the genotype as an ordinary program (with a header comment); with ``lineage``, merge its
        ancestry into ``folder/lineage.json``."""
        g = child.genotype if isinstance(child, Child) else child
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / (file_name or g.file_name)
        with atomic_write(path, "w", encoding="utf-8") as fh:
            fh.write(g.header(self.seed) + g.text)
        reason = child.reason if isinstance(child, Child) else ""
        if lineage:
            self.write_lineage(folder, [g.id], files={g.id: path.name}, reasons={g.id: reason} if reason else None)
        return path

    def write_lineage(self, folder: str | Path, ids: Sequence[str], *, files: dict[str, str] | None = None,
                      reasons: dict[str, str] | None = None) -> Path:
        """Merge the lineage of ``ids`` into ``folder/lineage.json`` (one entry per individual)."""
        path = Path(folder) / "lineage.json"
        data: dict = {"germinal": self.source_name, "seed": self.seed, "individuals": {}}
        if path.exists():
            try:
                old = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = None
            if isinstance(old, dict) and isinstance(old.get("individuals"), dict):
                data = old
        individuals = data["individuals"]
        for gid in ids:
            for g in self.lineage(gid):
                entry = individuals.setdefault(g.id, {})
                entry.update({"generation": g.generation, "parents": list(g.parents),
                              "operations": list(g.operations), "changes": list(g.changes)})
        for gid, name in (files or {}).items():
            individuals[gid]["file"] = name
        for gid, why in (reasons or {}).items():
            individuals[gid]["dropped"] = why
        data["probabilities"] = self.probabilities.to_dict()
        data["selected"] = [gen.parent.id for gen in self.generations]
        with atomic_write(path, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=1, sort_keys=True)
            fh.write("\n")
        return path

