"""Generated parts of the language reference (docs/language.md, docs/music.md), from the tables that
define them.

``python -m lsys_studio.lang.reference`` rewrites the generated blocks in place; a test fails
when the document and the tables disagree.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from lsys_studio.lang.functions import CONSTANTS, FUNCTIONS
from lsys_studio.music.commands import reference_markdown

__all__ = ["functions_markdown", "constants_markdown", "music_commands_markdown", "update_document", "BLOCKS"]


def functions_markdown() -> str:
    groups: dict[str, list] = {}
    for fn in FUNCTIONS.values():
        groups.setdefault(fn.group, []).append(fn)
    out = []
    for group, fns in groups.items():
        out.append(f"**{group}**\n")
        out.append("| function | arguments | meaning |")
        out.append("|---|---|---|")
        for fn in fns:
            out.append(f"| `{fn.name}` | {fn.arity_text()} | {fn.doc} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def constants_markdown() -> str:
    rows = ["| name | value |", "|---|---|"]
    rows += [f"| `{k}` | {v:g} |" for k, v in CONSTANTS.items()]
    return "\n".join(rows) + "\n"


def music_commands_markdown() -> str:
    """The player's command table (docs/music.md), from :data:`lsys_studio.music.commands.COMMANDS`."""
    return reference_markdown()


BLOCKS = {"functions": functions_markdown, "constants": constants_markdown,
          "music-commands": music_commands_markdown}


def update_document(text: str) -> str:
    """Replace each ``<!-- generated:NAME -->`` ... ``<!-- end:NAME -->`` block with its table."""
    for name, make in BLOCKS.items():
        pattern = re.compile(rf"(<!-- generated:{name} -->\n).*?(<!-- end:{name} -->)", re.S)
        text = pattern.sub(lambda m, make=make: m.group(1) + make() + m.group(2), text)
    return text


if __name__ == "__main__":  # pragma: no cover
    path = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/language.md")
    path.write_text(update_document(path.read_text()))
    print(f"updated {path}")
