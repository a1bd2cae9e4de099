"""The cellular developmental system (thesis chapter 9): master and instance cells in a world of
hierarchical systems, pools, rules updated in parallel, ``rate`` equations with event location.

:class:`CellWorld` runs a :class:`~lsys_studio.lang.cell_model.CellProgram`; it implements the
Development protocol (``interpret.cell_music.cell_development(model, seed=...)`` attaches the music interpreter).
"""

from lsys_studio.develop.cells.cell import Cell, Status
from lsys_studio.develop.cells.compile import CompiledProgram, Master, compile_program
from lsys_studio.develop.cells.pools import GridPool, ListPool, Pool, SpatialPool
from lsys_studio.develop.cells.world import DEFAULT_MAX_CELLS, DEFAULT_POOL_LIMIT, CellWorld, Interpreter

__all__ = ["CellWorld", "Interpreter", "Cell", "Status", "Pool", "ListPool", "GridPool", "SpatialPool",
           "Master", "CompiledProgram", "compile_program", "DEFAULT_POOL_LIMIT", "DEFAULT_MAX_CELLS"]
