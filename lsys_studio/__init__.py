"""LSys Studio engine: grow music and form from L-systems and developmental cell programs.

The engine never imports Qt; the GUI in ``ui/`` drives it through this public API.
"""

__version__ = "0.1.0"

from lsys_studio.errors import LSysError, SourceError  # noqa: E402
from lsys_studio.lang.loader import load  # noqa: E402

__all__ = ["load", "LSysError", "SourceError", "__version__"]
