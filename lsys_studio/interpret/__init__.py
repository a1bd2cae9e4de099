"""Interpretation: players turn developing words (and cells' command lists) into music events; the
turtle turns them into geometry; sonification turns geometry back into music.

:mod:`.commands` is the one table of player commands (Appendix B, 11.6.2, 11.7.1); :mod:`.player` is
the player state machine; :mod:`.composition` plays L-system compositions (several players deriving in
step) through the Development protocol and collects the events into a Performance.
:mod:`.turtle_commands` is the one table of turtle commands (Tables 6-1 to 6-4), :mod:`.turtle` the
vectorised turtle, :mod:`.turtle_time` geometry of timed systems at any time, :mod:`.sonify` the
geometric sonification of 11.4.2.
"""

from .commands import BY_NAME, COMMANDS, Command, Param
from .composition import LSystemComposition, development_for, perform, register_development
from .player import HeldNote, Player, PlayerState
from .sonify import sonify, sonify_performance
from .turtle import Turtle, TurtleError, TurtleSettings, check_program
from .turtle_commands import COMMANDS as TURTLE_COMMANDS
from .turtle_time import TurtleAnimation

__all__ = ["COMMANDS", "BY_NAME", "Command", "Param", "Player", "PlayerState", "HeldNote",
           "LSystemComposition", "development_for", "perform", "register_development",
           "Turtle", "TurtleSettings", "TurtleError", "check_program", "TurtleAnimation", "TURTLE_COMMANDS",
           "sonify", "sonify_performance"]
