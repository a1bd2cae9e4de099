"""Cell programs that ask for too much stop with a located error of our own before anything is allocated
or before the process stops answering: huge grids, negative pool limits, equations too stiff to follow."""

from __future__ import annotations

import pytest

from lsys_studio.errors import EvaluationError, GrowthLimitError, SourceError

GRID = "system g(integer w, integer h) {\n    pool grid(w, h);\n    module A() { }\n} A();\n"


def _error(cells, text, **options):
    with pytest.raises(SourceError) as info:
        cells.music(text, beats=1.0, **options)
    return info.value


@pytest.mark.parametrize("w, h, limit, which", [(100_000, 100_000, None, "its limit of 100000 cells"),
                                                 (1e12, 1e12, None, "its limit of 100000 cells"),
                                                 (20, 20, 100, "its limit of 100 cells")])
def test_a_grid_bigger_than_its_pool_limit_is_a_growth_limit_error_naming_pool_and_size(cells, w, h, limit, which):
    options = {} if limit is None else {"pool_limit": limit}
    exc = _error(cells, GRID + f"system top() {{ }} g({w:g}, {h:g});\n", **options)
    assert isinstance(exc, GrowthLimitError) and (exc.line, exc.column) == (2, 5)
    sites = int(w) * int(h)
    assert exc.message.startswith(f"the grid pool of system 'g' would have {int(w)} x {int(h)} = {sites:,} sites, "
                                  f"more than {which}")


def test_a_grid_within_its_limit_but_not_the_worlds_names_the_world(cells):
    exc = _error(cells, "system g {\n    pool grid(30, 30) limit(5000);\n    module A() { }\n} A();\n", max_cells=500)
    assert isinstance(exc, GrowthLimitError) and "more than the world's 500 cells" in exc.message


def test_a_grid_at_its_limit_still_fills(cells):
    perf = cells.music(GRID + "system top() { } g(10, 10);\n", beats=1.0, pool_limit=100)
    assert perf is not None


def test_a_negative_pool_limit_is_refused_at_the_pool_statement(cells):
    exc = _error(cells, "system s {\n    pool limit(-5);\n    module A() { }\n} A();\n")
    assert (exc.line, exc.column) == (2, 5)  # refused by the check, before running (issue 20)
    assert "the pool limit of system 's' must be 0 cells or more, not -5" in exc.message


def test_a_number_too_large_for_a_float_is_refused_where_it_is_written(cells):
    with pytest.raises(SourceError) as info:
        cells.parse("system s { pool spatial(1e400); module A() { } } A();")
    assert (info.value.line, info.value.column) == (1, 25) and "too large" in info.value.message


def test_equations_too_stiff_to_follow_stop_with_a_message_at_the_module(cells):
    text = ("system s {\n    module A(real x) {\n      rules:\n        : TRUE : rate x = -1e9 * x;\n    }\n"
            "} A(1);\n")
    exc = _error(cells, text)
    assert isinstance(exc, EvaluationError) and exc.line == 2
    assert "too stiff (or too erratic) to follow" in exc.message and "'s::A'" in exc.message
