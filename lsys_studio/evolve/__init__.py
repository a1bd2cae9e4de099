"""Interactive aesthetic evolution of genotypes (thesis chapter 10, 11.8): mutation operators, their
probabilities, populations with lineage, and rendering children in parallel."""

from .mutate_lsys import Mutant, MutationError, crossover_lsystems, mutate_lsystem
from .probabilities import GROUPS, OPERATORS, Operator, Probabilities

__all__ = ["Mutant", "MutationError", "mutate_lsystem", "crossover_lsystems", "Probabilities", "Operator",
           "OPERATORS", "GROUPS"]
