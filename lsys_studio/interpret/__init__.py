"""Interpretation: virtual players turn developing words (and cells' command lists) into music events.

:mod:`.commands` is the one table of player commands (Appendix B, 11.6.2, 11.7.1); :mod:`.player` is
the player state machine; :mod:`.composition` plays L-system compositions (several players deriving in
step) through the Development protocol and collects the events into a Performance.
"""

from .commands import BY_NAME, COMMANDS, Command, Param
from .composition import LSystemComposition, development_for, perform, register_development
from .player import HeldNote, Player, PlayerState

__all__ = ["COMMANDS", "BY_NAME", "Command", "Param", "Player", "PlayerState", "HeldNote",
           "LSystemComposition", "development_for", "perform", "register_development"]
