"""Interpretation: players turn developing words (and cells' command lists) into music events; the
turtle turns them into geometry; sonification turns geometry back into music.

:mod:`.commands` is the one table of player commands (Appendix B, 11.6.2, 11.7.1); :mod:`.player` is
the player state machine; :mod:`.composition` plays L-system compositions (several players deriving in
step) through the Development protocol and collects the events into a Performance.
:mod:`.turtle_commands` is the one table of turtle commands (Tables 6-1 to 6-4), :mod:`.turtle` the
vectorised turtle, :mod:`.turtle_time` geometry of timed systems at any time, :mod:`.sonify` the
geometric sonification of 11.4.2.
"""

from lsys_studio.geometry.turtle_commands import COMMANDS as TURTLE_COMMANDS
from lsys_studio.interpret.lsystem_music import LSystemComposition
from lsys_studio.interpret.player import HeldNote, Player, PlayerState
from lsys_studio.interpret.select import development_for, perform
from lsys_studio.interpret.sonify import sonify, sonify_performance
from lsys_studio.interpret.turtle import Turtle, TurtleError, TurtleSettings, check_program
from lsys_studio.interpret.turtle_time import TurtleAnimation
from lsys_studio.music.commands import BY_NAME, COMMANDS, Command, Param

__all__ = ["COMMANDS", "BY_NAME", "Command", "Param", "Player", "PlayerState", "HeldNote",
           "LSystemComposition", "development_for", "perform",
           "Turtle", "TurtleSettings", "TurtleError", "check_program", "TurtleAnimation", "TURTLE_COMMANDS",
           "sonify", "sonify_performance"]
