"""Geometry from cells (thesis 9.2.4): the turtle commands of every cell's geom list, read at a time.

The cells are read in pool order, as the music interpreter reads them; each geom list contributes its
turtle commands (Tables 6-1 to 6-4 and the colours of 9-4 and 9-8) with their arguments evaluated from
the cell's state, so a growing ``age`` or a ``rate`` variable animates the shape. The result is an
ordinary word for :class:`~lsys_studio.interpret.turtle.Turtle`, with each command's cell recorded so
that a view can say which cell drew what.
"""

from __future__ import annotations

from lsys_studio.develop.word import Alphabet, Word
from lsys_studio.geometry.turtle_commands import COMMANDS
from lsys_studio.interpret.turtle import Turtle, TurtleSettings

__all__ = ["turtle_commands", "cell_word", "cell_geometry"]


def turtle_commands(world, t: float | None = None, arrays: bool = True) -> list[tuple[object, str, tuple | None]]:
    """(cell, command, arguments) of every turtle command at time ``t`` (the world develops up to it;
    default: the time of its last update). ``arrays=False`` leaves out grid pools run as arrays."""
    t = world.now if t is None else t
    out = []
    with world.observe(t):
        for cell, _depth, cmds in world.walk(t, arrays=arrays):
            for name, args, _line, _col in cmds:
                if name in COMMANDS:
                    out.append((cell, name, tuple(float(a) for a in args) if args is not None else None))
    return out


def cell_word(world, t: float | None = None, cmds: list | None = None) -> tuple[Word, list[int]]:
    """The turtle commands at ``t`` (or ``cmds``, read already) as one word, and the uid of the cell
    each module came from."""
    cmds = turtle_commands(world, t) if cmds is None else cmds
    alphabet = Alphabet([name for _c, name, _a in cmds] or ["["])
    word = Word.from_modules(alphabet, [(name, args) for _c, name, args in cmds])
    return word, [c.uid for c, _n, _a in cmds]


def cell_geometry(world, t: float | None = None, turtle=None):
    """The geometry the cells draw at ``t`` (a Turtle for the program's settings unless one is given)."""
    word, ids = cell_word(world, t)
    if turtle is None:
        turtle = Turtle(TurtleSettings.from_program(world.program.settings_dict))
    return turtle.interpret(word, ids=ids)
