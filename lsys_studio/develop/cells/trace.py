"""The compact form of a developing world (thesis 9.3.3): each cell by its scoped name, a system shown
as the cells of its pool, so ``I [s2::A] s1::A`` is the pool of s1 holding an s2 system."""

from __future__ import annotations

from lsys_studio.develop.word import format_number

__all__ = ["compact", "pools"]


def _cell_text(c) -> str:
    params = c.params()
    if not params:
        return c.name
    parts = []
    for p in params:
        if isinstance(p, tuple):
            parts.append("(" + ",".join(format_number(v) for v in p) + ")")
        elif isinstance(p, str):
            parts.append(f'"{p}"')
        else:
            parts.append(format_number(p))
    return f"{c.name}({','.join(parts)})"


def compact(system) -> str:
    """The pool of ``system`` (a system cell), nested systems written as their own pools."""
    words: list[str] = []

    def walk(sys_cell) -> None:
        for c in sys_cell.sub:
            if c.sub is not None:
                walk(c)
            else:
                words.append(_cell_text(c))

    walk(system)
    text = " ".join(words)
    return text.replace("[ ", "[").replace(" ]", "]").replace("( ", "(").replace(" )", ")")


def pools(world) -> list[tuple[str, str]]:
    """(system name, its own pool in compact form without nesting) for every living system."""
    out = []
    for c in world.systems():
        if c is world.root:
            continue
        words = [f"<{x.name}>" if x.sub is not None else _cell_text(x) for x in c.sub]
        out.append((c.name, " ".join(words)))
    return out
