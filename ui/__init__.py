"""The LSys Studio desktop application (PySide6): the window, its panels and the bridge to the engine.

The engine (``lsys_studio``) never imports Qt; this package talks to it only through its public API and
turns its notifications into Qt signals (:mod:`.engine_bridge`). Start it with :func:`ui.app.run` or
``lsys-studio gui [FILE]``. Modules are imported on demand so ``import ui`` stays cheap.
"""

__all__ = ["app", "main_window", "settings", "document", "editor", "pianoroll", "view3d", "conductor_panel",
           "players_panel", "cell_tree", "messages", "engine_bridge"]
