"""The languages of LSys Studio: lark grammars beside their transformers, expressions, functions.

``parse_lsys`` reads the ``.lsys`` language (thesis 5.3, 6.1-6.2, 6.8); the expression core
(:mod:`.expr`, :mod:`.functions`) is shared with the ``.cell`` language.
"""

from lsys_studio.lang.expr import Expr, evaluate
from lsys_studio.lang.functions import CONSTANTS, FUNCTIONS
from lsys_studio.lang.lsys_parser import parse_lsys
from lsys_studio.lang.lsystem_model import LSystem, ModuleTemplate, Pattern, Production
from lsys_studio.lang.source import Source, preprocess

__all__ = ["parse_lsys", "LSystem", "Production", "Pattern", "ModuleTemplate", "Expr", "evaluate",
           "FUNCTIONS", "CONSTANTS", "Source", "preprocess"]
