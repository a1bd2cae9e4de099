"""Development: turning a model into what it grows (thesis 5.3, 8, 9, 11.5.5).

:mod:`.protocol` is the Development protocol every developing system implements; :mod:`.discrete`
rewrites L-systems in parallel steps (with the fast paths of :mod:`.vectorized` and
:mod:`.codegen`); words are stored compactly (:mod:`.word`). :mod:`.timed` holds timed L-systems
(D(word, t) and the incremental algorithm), :mod:`.hierarchical` L-systems inside successors, and
:mod:`.cells` the cell engine of chapter 9.
"""

from lsys_studio.develop.discrete import CompiledLSystem, compile_lsystem
from lsys_studio.develop.hierarchical import HierarchicalLSystem, compile_hierarchical
from lsys_studio.develop.protocol import Development
from lsys_studio.develop.timed import TimedSystem, TimedWord, timed_word_text
from lsys_studio.develop.word import Alphabet, Module, Word

__all__ = ["CompiledLSystem", "compile_lsystem", "Word", "Module", "Alphabet", "Development",
           "TimedSystem", "TimedWord", "timed_word_text", "HierarchicalLSystem", "compile_hierarchical"]
