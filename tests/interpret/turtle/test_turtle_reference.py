"""The vectorised turtle and the plain per-module reference turtle draw the same thing, on random words."""

import random

import numpy as np
import pytest

from lsys_studio.develop.engines import derive
from lsys_studio.geometry.turtle_commands import COMMANDS
from lsys_studio.interpret.turtle import Turtle, TurtleSettings
from lsys_studio.interpret.turtle_reference import ReferenceTurtle

TURNS = "+-&^\\/"


def random_modules(rng: random.Random, n: int, *, planar: bool, params: bool) -> list:
    names = [c for c in (*COMMANDS, "X") if not (planar and c in "&^\\/")]
    out, depth = [], 0
    for _ in range(n):
        name = rng.choice(names)
        if name == "]" and depth == 0:
            name = "["
        depth += {"[": 1, "]": -1}.get(name, 0)
        p = None
        if params and name in COMMANDS and COMMANDS[name].arity and rng.random() < 0.5:
            k = rng.randint(0, COMMANDS[name].arity)
            p = tuple(round(rng.uniform(-90, 90) if name in TURNS else rng.uniform(-2, 3), 3) for _ in range(k))
        out.append((name, p))
    return out


@pytest.mark.parametrize("seed", range(40))
def test_random_words_give_the_same_geometry(seed, make_word, same_geometry):
    rng = random.Random(seed)
    mods = random_modules(rng, rng.randint(1, 120), planar=seed % 3 == 0, params=seed % 2 == 0)
    settings = TurtleSettings(angle=rng.choice([90.0, 22.5, 30.0]), length=rng.choice([1.0, 0.5]),
                              width=rng.choice([0.0, 0.05]))
    scale = [rng.uniform(0.5, 1.5) for _ in mods] if seed % 5 == 0 else None
    word = make_word(*mods)
    same_geometry(Turtle(settings).interpret(word, scale=scale, links=True),
                  ReferenceTurtle(settings).interpret(word, scale=scale))


@pytest.mark.parametrize("seed", range(10))
def test_detached_frames_are_stored_and_restored_alike(seed, make_word, same_geometry):
    rng = random.Random(100 + seed)
    mods = random_modules(rng, 80, planar=seed % 2 == 0, params=True)
    word = make_word(*mods)
    ids = list(range(len(word)))
    stores = {}, {}
    for turtle, store in zip((Turtle(), ReferenceTurtle()), stores, strict=True):
        turtle.interpret(word, ids=ids, detached=store)
    assert stores[0].keys() == stores[1].keys()
    for k in stores[0]:
        np.testing.assert_allclose(stores[0][k][0], stores[1][k][0], atol=1e-9)
        q0, q1 = np.array(stores[0][k][1]), np.array(stores[1][k][1])
        assert min(np.abs(q0 - q1).max(), np.abs(q0 + q1).max()) < 1e-9  # q and -q are the same rotation
    scale = [rng.uniform(0.5, 1.5) for _ in mods]  # a later time: the parents have grown
    same_geometry(Turtle().interpret(word, scale=scale, ids=ids, detached=stores[0], links=True),
                  ReferenceTurtle().interpret(word, scale=scale, ids=ids, detached=stores[1]))


def test_a_derived_plant_is_drawn_alike(grammars, same_geometry):
    import lsys_studio

    model = lsys_studio.load(grammars / "turtle_plant_3d.lsys")
    word = derive(model, 5)
    turtle = Turtle.for_model(model)
    same_geometry(turtle.interpret(word, links=True),
                  ReferenceTurtle(turtle.settings, turtle.equivalents).interpret(word))
