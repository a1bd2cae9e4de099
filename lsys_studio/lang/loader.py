"""``load(path_or_text)``: the one entry point from a file or a string to a model."""

from __future__ import annotations

import stat
from pathlib import Path

from lsys_studio.errors import SourceError, UsageError
from lsys_studio.lang.cell_model import CellProgram
from lsys_studio.lang.cell_parser import parse_cell
from lsys_studio.lang.lsys_parser import parse_lsys
from lsys_studio.lang.lsystem_model import LSystem
from lsys_studio.lang.program import ProgramKind

__all__ = ["load", "read_program", "parse_program", "kind_of_file", "PROGRAM_SUFFIXES"]

PROGRAM_SUFFIXES = (".lsys", ".cell")  # what a program file is called; check skips anything else
MAX_PROGRAM_BYTES = 8 * 1024 * 1024  # the largest program file read


def read_program(path_or_text: str | Path) -> tuple[str, str, Path | None]:
    """(text, display name, folder) for a path, or for program text given directly."""
    if isinstance(path_or_text, Path) or ("\n" not in path_or_text and ";" not in path_or_text
                                          and "{" not in path_or_text):
        path = Path(path_or_text)
        try:
            info = path.stat()
            if not stat.S_ISREG(info.st_mode) and not stat.S_ISDIR(info.st_mode):
                raise UsageError(f"cannot read {path}: it is not a regular file (a pipe or a device?)")
            if info.st_size > MAX_PROGRAM_BYTES:
                raise UsageError(f"{path} is {info.st_size:,} bytes; a program may be at most {MAX_PROGRAM_BYTES:,}")
            text = path.read_text(encoding="utf-8-sig")  # a byte-order mark some editors write is not text
        except FileNotFoundError:
            raise UsageError(f"no such file: {path}") from None
        except IsADirectoryError:
            raise UsageError(f"{path} is a folder, not a program") from None
        except UnicodeDecodeError:
            raise UsageError(f"cannot read {path}: it is not a text file (UTF-8)") from None
        except PermissionError:
            raise UsageError(f"cannot read {path}: permission denied") from None
        except OSError as exc:
            raise UsageError(f"cannot read {path}: {exc}") from None
        return text, str(path), path.resolve().parent
    return str(path_or_text), "<string>", None


def kind_of_file(name: str | Path | None) -> ProgramKind:
    """The language of a program file by its name: ``"cell"`` for ``.cell``, else ``"lsys"``."""
    return "cell" if name is not None and str(name).endswith(".cell") else "lsys"


def parse_program(text: str, kind: str, name: str = "<string>", folder: Path | None = None) -> LSystem | CellProgram:
    """The one parse by kind: program ``text`` in language ``kind`` ("lsys" or "cell") as its model
    (raises SourceError with located diagnostics)."""
    if kind == "lsys":
        return parse_lsys(text, name, folder)
    if kind == "cell":
        return parse_cell(text, name, folder)
    raise UsageError(f"unknown program kind '{kind}' (expected lsys or cell)")


def load(path_or_text: str | Path, *, kind: str | None = None) -> LSystem | CellProgram:
    """Parse a program (a ``.lsys`` or ``.cell`` file, or program text) and return its model
    (a :class:`~lsys_studio.lang.program.Program`)."""
    text, name, folder = read_program(path_or_text)
    return parse_program(text, kind or kind_of_file(name), name, folder)


__all__ += ["SourceError"]
