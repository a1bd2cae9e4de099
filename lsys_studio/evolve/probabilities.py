"""Mutation probabilities (thesis 10.3.4): one per operator, grouped, adjustable at any time.

Each probability is the chance that its operator acts each time it is considered (per module, per
production, per expression node, ... as :attr:`Operator.per` says), so larger genotypes see more
mutations. A group factor scales every operator of a group at once while keeping their ratios (the
thesis's hierarchical controls); a global factor scales everything. :class:`Probabilities` is immutable:
an adjustment makes a new object, which the next generation picks up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from lsys_studio.errors import UsageError

__all__ = ["Operator", "OPERATORS", "GROUPS", "Probabilities"]


@dataclass(frozen=True, slots=True)
class Operator:
    """One mutation operator: its thesis label, group, default probability and what it is tried on."""

    key: str
    group: str
    default: float
    per: str
    doc: str


#: Every mutation operator, in thesis order (10.3.1-10.3.3), then the cell-program operators.
OPERATORS: tuple[Operator, ...] = (
    Operator("A.1", "successor", 0.04, "successor module", "remove a module from a successor"),
    Operator("A.2", "successor", 0.03, "successor module", "add a copy of a module already in the successor"),
    Operator("A.3", "successor", 0.04, "successor module", "change a module into another one of the successor"),
    Operator("A.4", "successor", 0.06, "successor", "add a new module drawn from the mutable alphabet psi"),
    Operator("B.1", "production set", 0.04, "production", "split a production into two stochastic ones"),
    Operator("B.2", "production set", 0.03, "symbol without production", "create a production for an "
             "identity symbol"),
    Operator("B.3", "production set", 0.02, "production", "delete a production (its probability goes to "
             "its siblings)"),
    Operator("B.4", "production set", 0.08, "stochastic production", "change a production's probability"),
    Operator("C.1", "condition", 0.04, "parametric production", "split into two productions with conditions"),
    Operator("C.2", "condition", 0.10, "condition", "mutate a condition (relational and logical "
             "operators)"),
    Operator("D.1", "expression", 0.08, "variable", "change a variable into another formal parameter"),
    Operator("D.2", "expression", 0.10, "constant", "add a random amount to a constant"),
    Operator("D.3", "expression", 0.05, "operator", "change an operator into another of the same arity"),
    Operator("D.4", "expression", 0.03, "expression node", "make the node an argument of a new operator"),
    Operator("D.5", "expression", 0.03, "operator", "reduce an expression to one of its operands"),
    Operator("T.1", "age", 0.10, "timed module", "add a random amount to a birth or terminal age"),
    Operator("T.2", "age", 0.10, "development function", "mutate a development function like an "
             "expression"),
    Operator("K.1", "cell", 0.10, "rule predicate", "mutate a cell rule's predicate"),
    Operator("K.2", "cell", 0.10, "state initialisation", "add a random amount to a state constant"),
    Operator("K.3", "cell", 0.06, "successor list", "mutate a rule's successor list (remove, copy, change, add)"),
    Operator("K.4", "cell", 0.10, "geom parameter", "mutate a geom (music or form) parameter expression"),
    Operator("K.5", "cell", 0.05, "calculation or cell argument", "mutate a rule's calculation or a successor "
             "cell's argument like an expression"),
)
_BY_KEY = {op.key: op for op in OPERATORS}
GROUPS: tuple[str, ...] = tuple(dict.fromkeys(op.group for op in OPERATORS))


def _check_unit(what: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0):
        raise UsageError(f"{what} must be a number of 0 or more, not {value!r}")
    return value


@dataclass(frozen=True)
class Probabilities:
    """Per-operator probabilities in [0, 1] with group and global factors; ``p["A.1"]`` is the effective value."""

    rates: tuple[tuple[str, float], ...] = ()  # overrides of the operator defaults
    groups: tuple[tuple[str, float], ...] = ()  # group factors (1 when absent)
    scale: float = 1.0

    def __post_init__(self):
        for key, value in self.rates:
            if key not in _BY_KEY:
                raise UsageError(f"unknown mutation operator '{key}' (known: {', '.join(_BY_KEY)})")
            if not 0 <= value <= 1:
                raise UsageError(f"the probability of {key} must be in [0, 1], not {value!r}")
        for group, value in self.groups:
            if group not in GROUPS:
                raise UsageError(f"unknown mutation group '{group}' (known: {', '.join(GROUPS)})")
            _check_unit(f"the factor of group '{group}'", value)
        _check_unit("the overall mutation factor", self.scale)

    def rate(self, key: str) -> float:
        """The operator's own probability, before the group and global factors."""
        if key not in _BY_KEY:
            raise UsageError(f"unknown mutation operator '{key}'")
        return dict(self.rates).get(key, _BY_KEY[key].default)

    def group_factor(self, group: str) -> float:
        return dict(self.groups).get(group, 1.0)

    def __getitem__(self, key: str) -> float:
        op = _BY_KEY.get(key)
        if op is None:
            raise KeyError(key)
        return min(1.0, self.rate(key) * self.group_factor(op.group) * self.scale)

    def effective(self) -> dict[str, float]:
        return {op.key: self[op.key] for op in OPERATORS}

    # ---- adjustments (each returns a new object)
    def with_rate(self, key: str, value: float) -> Probabilities:
        rates = dict(self.rates)
        rates[key] = float(value)
        return Probabilities(tuple(rates.items()), self.groups, self.scale)

    def with_rates(self, values: Mapping[str, float]) -> Probabilities:
        out = self
        for key, value in values.items():
            out = out.with_rate(key, value)
        return out

    def with_group(self, group: str, factor: float) -> Probabilities:
        groups = dict(self.groups)
        groups[group] = float(factor)
        return Probabilities(self.rates, tuple(groups.items()), self.scale)

    def scaled(self, factor: float) -> Probabilities:
        return Probabilities(self.rates, self.groups, float(factor))

    @classmethod
    def only(cls, *keys: str, value: float = 1.0) -> Probabilities:
        """Every operator off except ``keys`` (at ``value``): for focused search, and for tests."""
        return cls(tuple((op.key, value if op.key in keys else 0.0) for op in OPERATORS))

    # ---- files (lineage.json, the CLI's --rates)
    def to_dict(self) -> dict:
        return {"rates": dict(self.rates), "groups": dict(self.groups), "scale": self.scale}

    @classmethod
    def from_dict(cls, data: Mapping) -> Probabilities:
        if not isinstance(data, Mapping):
            raise UsageError("mutation probabilities must be a JSON object with 'rates', 'groups', 'scale'")
        unknown = set(data) - {"rates", "groups", "scale"}
        if unknown:
            raise UsageError(f"unknown key(s) in mutation probabilities: {', '.join(sorted(unknown))}")
        try:
            rates = tuple((str(k), float(v)) for k, v in dict(data.get("rates", {})).items())
            groups = tuple((str(k), float(v)) for k, v in dict(data.get("groups", {})).items())
            scale = float(data.get("scale", 1.0))
        except (TypeError, ValueError) as exc:
            raise UsageError(f"mutation probabilities: {exc}") from None
        return cls(rates, groups, scale)
