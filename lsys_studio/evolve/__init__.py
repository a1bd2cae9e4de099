"""Interactive aesthetic evolution of genotypes (thesis chapter 10, 11.8): mutation operators for ``.lsys``
and ``.cell`` programs with grouped probabilities, crossover, populations with lineage, and rendering the
children of a generation in parallel worker processes with time and size limits, and hearing a population
by pointing at it (11.8)."""

from lsys_studio.evolve.audition import AuditionMix, proximity_weights
from lsys_studio.evolve.mutant import Mutant, MutationError, RoundTripError
from lsys_studio.evolve.mutate_cell import crossover_cells, mutate_cell
from lsys_studio.evolve.mutate_lsys import crossover_lsystems, mutate_lsystem
from lsys_studio.evolve.offspring import (
    Phenotype,
    RenderOptions,
    RenderPool,
    RenderTask,
    develop_child,
    render_all,
)
from lsys_studio.evolve.population import PARENT, Child, Generation, Genotype, Population, crossover, mutate
from lsys_studio.evolve.probabilities import GROUPS, OPERATORS, Operator, Probabilities

__all__ = [
    "Probabilities", "Operator", "OPERATORS", "GROUPS",
    "Mutant", "MutationError", "RoundTripError", "mutate", "crossover",
    "mutate_lsystem", "crossover_lsystems", "mutate_cell", "crossover_cells",
    "Population", "Generation", "Genotype", "Child", "PARENT",
    "RenderOptions", "RenderTask", "RenderPool", "Phenotype", "develop_child", "render_all",
    "AuditionMix", "proximity_weights",
]
