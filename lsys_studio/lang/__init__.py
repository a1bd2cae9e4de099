"""The languages of LSys Studio: lark grammars beside their transformers, expressions, functions.

``parse_lsys`` reads the ``.lsys`` language (thesis 5.3, 6.1-6.2, 6.8); the expression core
(:mod:`.expr`, :mod:`.functions`) is shared with the ``.cell`` language.
"""

from .expr import Expr, evaluate
from .functions import CONSTANTS, FUNCTIONS
from .lsys import parse_lsys
from .model import LSystem, ModuleTemplate, Pattern, Production
from .source import Source, preprocess

__all__ = ["parse_lsys", "LSystem", "Production", "Pattern", "ModuleTemplate", "Expr", "evaluate",
           "FUNCTIONS", "CONSTANTS", "Source", "preprocess"]
