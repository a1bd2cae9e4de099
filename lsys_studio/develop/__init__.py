"""Development: turning a model into what it grows (thesis 5.3, 8, 9).

:mod:`.discrete` rewrites L-systems in parallel steps; words are stored compactly (:mod:`.word`).
"""

from .discrete import CompiledLSystem, compile_lsystem
from .word import Alphabet, Module, Word

__all__ = ["CompiledLSystem", "compile_lsystem", "Word", "Module", "Alphabet"]
