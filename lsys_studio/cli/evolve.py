"""``evolve``: scripted exploration by mutation (thesis chapter 10) without a human choosing each parent.

``lsys-studio evolve FILE --children 16 --generations G --seed S -o DIR`` writes DIR/g000.lsys (the germinal
genotype), DIR/gen-001/ ... with each generation's kept children as programs, the dropped ones under
dropped/, a listing.txt per generation, and DIR/lineage.json. The next parent is picked by ``--pick``.
"""

from __future__ import annotations

import json
import random
import shutil
import sys
from pathlib import Path

from lsys_studio.cli import plural
from lsys_studio.errors import UsageError
from lsys_studio.evolve.offspring import RenderOptions
from lsys_studio.evolve.population import PARENT, Population
from lsys_studio.evolve.probabilities import GROUPS, Probabilities
from lsys_studio.export.atomic import check_output_folder

__all__ = ["register", "PICKS"]

PICKS = ("random", "first", "most-notes", "fewest-notes", "longest-word")


def register(sub) -> None:
    p = sub.add_parser("evolve", help="breed generations of mutated children of a program and write them out",
                       description="Breed generations of mutated children of FILE (thesis chapter 10) without "
                                   "a human choosing each parent. DIR gets g000 (the germinal program), "
                                   "gen-001/ ... (each generation's kept children, the dropped ones under "
                                   "dropped/, a listing.txt) and lineage.json; --pick chooses the next parent.")
    p.add_argument("file", metavar="FILE", help="the germinal genotype (.lsys or .cell)")
    p.add_argument("--children", type=int, default=16, help="children per generation (default 16)")
    p.add_argument("--generations", type=int, default=1, help="number of generations (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the whole run (default 0)")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="folder for the generations: new (its parent must exist) or empty")
    p.add_argument("--force", action="store_true",
                   help="write into a folder an earlier run filled, removing that run's files first")
    p.add_argument("--pick", choices=PICKS, default="random",
                   help="how the next parent is chosen among the kept children (default random)")
    p.add_argument("--steps", type=int, default=None, help="derivation steps per child (default: the program's)")
    p.add_argument("--beats", type=float, default=None, help="cut each child's music here (default: no cut)")
    p.add_argument("--time-limit", type=float, default=5.0, help="seconds of development per child (default 5)")
    p.add_argument("--size-limit", type=int, default=200_000, help="modules per word (default 200,000)")
    p.add_argument("--workers", type=int, default=None, help="worker processes, 1 or more (default: all cores)")
    p.add_argument("--psi", default=None, metavar="SYMBOLS",
                   help="the mutable alphabet, symbols separated by spaces (default: every symbol)")
    p.add_argument("--rates", default=None, metavar="JSON", help="a JSON file of mutation probabilities "
                   "({\"rates\": {\"A.1\": 0.1}, \"groups\": {\"successor\": 2}, \"scale\": 1})")
    p.add_argument("--rate", action="append", default=[], metavar="OP=P",
                   help="set one operator's probability, e.g. --rate B.3=0 (repeatable)")
    p.add_argument("--group", action="append", default=[], metavar="GROUP=FACTOR",
                   help=f"scale a group of operators ({', '.join(GROUPS)}), e.g. --group expression=0.5")
    p.set_defaults(func=cmd_evolve)


def _pairs(values: list[str], what: str) -> dict[str, float]:
    out = {}
    for v in values:
        key, sep, num = v.partition("=")
        try:
            if not sep:
                raise ValueError
            out[key.strip()] = float(num)
        except ValueError:
            raise UsageError(f"--{what} wants NAME=NUMBER, not '{v}'") from None
    return out


def probabilities_from_args(args) -> Probabilities:
    probs = Probabilities()
    if args.rates:
        try:
            data = json.loads(Path(args.rates).read_text(encoding="utf-8"))
        except OSError as exc:
            raise UsageError(f"cannot read {args.rates}: {exc}") from None
        except ValueError as exc:
            raise UsageError(f"{args.rates} is not JSON: {exc}") from None
        probs = Probabilities.from_dict(data)
    probs = probs.with_rates(_pairs(args.rate, "rate"))
    for group, factor in _pairs(args.group, "group").items():
        probs = probs.with_group(group, factor)
    return probs


def _pick(children, how: str, rng: random.Random) -> int:
    if how == "first":
        return 0
    if how == "random":
        return rng.randrange(len(children))
    key = {"most-notes": lambda c: c.phenotype.notes, "fewest-notes": lambda c: -c.phenotype.notes,
           "longest-word": lambda c: c.phenotype.word_length}[how]
    return max(range(len(children)), key=lambda i: key(children[i]))


_RUN_FILES = ("g000.*", "lineage.json", "gen-[0-9][0-9][0-9]")  # what a run writes into DIR


def prepare_output(folder: str, force: bool) -> Path:
    """The output folder, checked before any breeding: a new folder (its parent must exist, as render's
    outputs' folders must) or an empty one; with ``force``, one an earlier run filled, its files removed."""
    out = Path(check_output_folder(folder, "the generations into"))
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise UsageError(f"{folder} is not empty (an earlier run?): give a new or empty folder, or --force "
                             "to remove the earlier run's g000, gen-NNN/ and lineage.json first")
        for pattern in _RUN_FILES:
            for path in out.glob(pattern):  # a link is removed, never followed (nor what it points to)
                try:
                    shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
                except OSError as exc:
                    raise UsageError(f"cannot remove the earlier run's {path}: {exc.strerror or exc}") from None
    out.mkdir(exist_ok=True)
    return out


def cmd_evolve(args) -> int:
    if args.generations < 1:
        raise UsageError("--generations must be 1 or more")
    if args.children < 1:
        raise UsageError("--children must be 1 or more")
    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be 1 or more (leave it out to use every core)")
    if not Path(args.file).is_file():
        raise UsageError(f"{args.file} is a folder, not a program" if Path(args.file).is_dir()
                         else f"no such file: {args.file}")
    options = RenderOptions(steps=args.steps, beats=args.beats, time_limit=args.time_limit,
                            size_limit=args.size_limit)
    out = prepare_output(args.output, args.force)
    psi = args.psi.split() if args.psi is not None else None
    with Population(Path(args.file), children=args.children, probabilities=probabilities_from_args(args),
                    psi=psi, seed=args.seed, options=options, workers=args.workers) as pop:
        pop.save(pop.germinal, out)
        gen = pop.breed()
        for number in range(1, args.generations + 1):
            folder = out / f"gen-{number:03d}"
            folder.mkdir(parents=True, exist_ok=True)
            files = {c.id: pop.save(c, folder, lineage=False).relative_to(out).as_posix() for c in gen.children}
            files.update({c.id: pop.save(c, folder / "dropped", lineage=False).relative_to(out).as_posix()
                          for c in gen.dropped})
            pop.write_lineage(out, list(files), files=files, reasons={c.id: c.reason for c in gen.dropped})
            listing = gen.listing()
            if number < args.generations:
                if gen.children:
                    index = _pick(gen.children, args.pick, random.Random(f"{args.seed}:pick:{number}"))
                    listing += f"next parent: {gen.children[index].id} ({args.pick})\n"
                else:
                    index = PARENT
                    listing += f"next parent: {gen.parent.id} again (no child was kept)\n"
            (folder / "listing.txt").write_text(listing, encoding="utf-8")
            sys.stdout.write(listing)
            if number < args.generations:
                gen = pop.select(index)
    print(f"evolve: {plural(args.generations, 'generation')} written to {out}/")
    return 0
