"""The work budget of a derivation: the size limit bounds one word, this bounds all its steps together.

Without it ``derive -n 1000000000`` of ``axiom: C; C -> C;`` runs for ever in flat memory. Each step of a
derivation costs the modules of the word it makes, at least :data:`STEP_COST`; a derivation may spend
:data:`MAX_DERIVATION_WORK` (``--max-work N`` on the command line). A count too large to fit is refused before
any work; otherwise the error comes at the step that overspends, located like the piece's budget (at the
program's ``set steps``, else its first line).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Protocol, TypeVar

from lsys_studio.errors import GrowthLimitError
from lsys_studio.lang.lsystem_model import LSystem
from lsys_studio.lang.source import setting_error

__all__ = ["CONTEXT_MODULE_COST", "HIERARCHICAL_MODULE_COST", "MAX_DERIVATION_WORK", "STEP_COST",
           "TIMED_REWRITE_COST", "WorkBudget", "bounded"]

#: What one derivation may spend: 100,000 steps of a small word, or about 100 million modules rewritten
#: (on this machine 1-10 s of the slowest engines; a 10-million-module word's 34 steps of algae spend 25 M).
MAX_DERIVATION_WORK = 100_000_000
STEP_COST = 1_000  # a step costs at least this much (a one-module step is not free: 2-50 µs of bookkeeping)
#: What a module of a step costs in the engines slower than the core rewriter (its vectorised and generated
#: steps run at 0.1-0.4 µs a module): hierarchical systems about 0.65 µs, music-context matching about 5 µs.
HIERARCHICAL_MODULE_COST = 5
CONTEXT_MODULE_COST = 40
#: A timed module rewritten one at a time (the timed word at a time, thesis 8.2) costs as much as this many
#: modules of a discrete step: about 10 µs against 0.1 µs, so the budget is about 5 s of timed rewriting.
TIMED_REWRITE_COST = 200


class _Sized(Protocol):
    def __len__(self) -> int: ...


W = TypeVar("W", bound=_Sized)


class WorkBudget:
    """The work a derivation of ``model`` may still do; with ``steps``, refuses at once a count of steps that
    alone would overspend."""

    def __init__(self, model: LSystem, steps: int | None = None, limit: int | None = None, module_cost: int = 1):
        self.model, self.steps, self.module_cost = model, steps, module_cost
        self.limit = limit if limit is not None else MAX_DERIVATION_WORK
        if self.limit < STEP_COST:
            raise ValueError(f"the derivation budget must be at least {STEP_COST:,}")
        self.spent = 0
        if steps is not None and steps * STEP_COST > self.limit:
            raise self._error(f"{steps:,} derivation steps are more than the derivation budget of {self.limit:,} "
                              f"allows (at most {self.limit // STEP_COST:,} steps, fewer for large words)", _STEPS)

    def spend_step(self, step: int, modules: int) -> None:
        """Count derivation step ``step``, which made a word of ``modules`` modules."""
        self.spend(max(STEP_COST, modules * self.module_cost), f"derivation step {step:,} of {self.steps or step:,}",
                   _STEPS)

    def spend_rewrites(self, count: int, t: float) -> None:
        """Count ``count`` timed modules rewritten at global time ``t``."""
        self.spend(count * TIMED_REWRITE_COST, f"developing the timed word to time {t:g}", _TIMED)

    def spend(self, cost: int, where: str, rule: str) -> None:
        self.spent += cost
        if self.spent > self.limit:
            raise self._error(f"{where} spends {self.spent:,}, more than the derivation budget of {self.limit:,}",
                              rule)

    def _error(self, what: str, rule: str) -> GrowthLimitError:
        """The budget's error at the program's ``set steps``, else its axiom."""
        model = self.model
        message = f"{what}; {rule}, or raise the budget with --max-work N"
        return GrowthLimitError(setting_error(model.source_text, model.name, model.folder, "steps", message,
                                              "axiom").first)


_STEPS = (f"a step costs the modules of its word (more in hierarchical and music-context systems), at least "
          f"{STEP_COST:,}; derive fewer steps")
_TIMED = f"a timed module rewritten costs {TIMED_REWRITE_COST}; ask for an earlier time"


def bounded(words: Iterator[W], budget: WorkBudget) -> Iterator[W]:
    """``words`` (mu_0, mu_1, ...) with each step after mu_0 spent from ``budget``."""
    for k, word in enumerate(words):
        if k:
            budget.spend_step(k, len(word))
        yield word
