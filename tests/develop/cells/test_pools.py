"""Pools (thesis 9.6.1.4): one-dimensional lists, two-dimensional grids with von Neumann and Moore
neighbourhoods, spatial pools with a distance context; and pool-size limits (9.6.1.7)."""

import pytest

from lsys_studio.develop.cells import GridPool, ListPool, SpatialPool
from lsys_studio.develop.cells.trace import compact


def system(world, name):
    return next(c for c in world.systems() if c.name == name)


def test_a_list_context_reads_several_cells_on_each_side(cells):
    text = """system s {
        module N(real v) { }
        module A() { real got = 0; rules: N(a) N(b) me N(c) : got == 0 : got = a * 100 + b * 10 + c; }
    } N(1) N(2) A() N(3) N(4);"""
    world = cells.world(text, timestep=1)
    assert isinstance(system(world, "s").sub, ListPool)
    world.develop(1.5)
    assert next(c for c in world.cells() if c.name == "s::A").state()["got"] == 123


LIFE = """system life {{
    pool grid(5, 5) moore {wrap};
    module L(real alive) {{
      rules:
        (L(a) L(b) L(c))(L(d) me L(e))(L(f) L(g) L(h)) : TRUE :
            alive = if(alive, if(a+b+c+d+e+f+g+h == 2 || a+b+c+d+e+f+g+h == 3, 1, 0),
                       if(a+b+c+d+e+f+g+h == 3, 1, 0));
    }}
}} {axiom};"""
BLINKER = " ".join(f"L({1 if (x, y) in ((1, 2), (2, 2), (3, 2)) else 0})" for y in range(5) for x in range(5))


def grid_text(world):
    pool = system(world, "life").sub
    return ["".join("#" if pool.sites[y * 5 + x].s[0] else "." for x in range(5)) for y in range(5)]


@pytest.mark.parametrize("wrap", ["wrap", ""])
def test_a_moore_grid_runs_the_game_of_life_blinker(cells, wrap):
    world = cells.world(LIFE.format(wrap=wrap, axiom=BLINKER), timestep=1)
    assert isinstance(system(world, "life").sub, GridPool)
    horizontal = [".....", ".....", ".###.", ".....", "....."]
    vertical = [".....", "..#..", "..#..", "..#..", "....."]
    assert grid_text(world) == horizontal
    for k in range(1, 5):
        world.develop(k + 0.5)
        assert grid_text(world) == (vertical if k % 2 else horizontal)


def test_a_grid_without_wrap_has_no_neighbours_beyond_its_edges(cells):
    text = """system g { pool grid(3, 1) vonneumann;
        module C(real v) { real left = -1; rules: C(l) me : left < 0 : left = l; } } C(1) C(2) C(3);"""
    world = cells.world(text, timestep=1)
    world.develop(1.5)
    assert [c.state()["left"] for c in system(world, "g").sub] == [-1, 1, 2]
    wrapped = cells.world(text.replace("vonneumann;", "vonneumann wrap;"), timestep=1)
    wrapped.develop(1.5)
    assert [c.state()["left"] for c in system(wrapped, "g").sub] == [3, 1, 2]


def test_a_short_axiom_is_repeated_until_the_grid_is_full(cells):
    world = cells.world("system g { pool grid(4, 3); module A(real k) { } module B() { } } A(1) B;")
    pool = system(world, "g").sub
    assert len(pool) == 12
    assert [c.name.split("::")[-1] for c in pool][:5] == ["A", "B", "A", "B", "A"]


def test_on_a_grid_new_cells_are_placed_around_me(cells):
    text = """system g { pool grid(3, 3);
        module E() { rules: : age > 0 : -> ; }
        module S() { rules: : age > 0.5 && age < 0.7 : -> (S)(S me S)(S); }
    } E E E E S E E E E;"""
    world = cells.world(text, timestep=0.25)
    world.develop(0.3)
    assert len(system(world, "g").sub) == 1
    world.develop(1)
    pool = system(world, "g").sub
    assert [(c.index % 3, c.index // 3) for c in pool] == [(1, 0), (0, 1), (1, 1), (2, 1), (1, 2)]


def test_a_spatial_context_matches_cells_within_its_radius(cells):
    text = """system p { pool spatial(1.5);
        module P(vector position) { real near = 0; rules: P(q) me : near == 0 : near = 1; }
    } P(vec(0, 0, 0)) P(vec(1, 0, 0)) P(vec(5, 5, 0));"""
    world = cells.world(text, timestep=1)
    assert isinstance(system(world, "p").sub, SpatialPool)
    world.develop(1.5)
    assert [c.state()["near"] for c in system(world, "p").sub] == [1, 1, 0]


def test_pool_limit_is_inherited_from_the_parent_unless_a_system_sets_its_own(cells):
    text = """pool limit(64);
    system outer { system inner { module a { rules: : age > timestep : -> a a; } } a; } inner;
    system own { pool limit(8); module b { rules: : age > timestep : -> b b; } } b;
    system main { } outer own;"""
    world = cells.world(text)
    world.develop(5)
    assert len(system(world, "outer::inner").sub) == 64 and system(world, "outer::inner").sub.limit == 64
    assert len(system(world, "own").sub) == 8 and system(world, "own").sub.limit == 8
    assert len([w for w in world.warnings if "limit" in w.message]) == 2


def test_the_root_limit_is_the_default_and_can_be_changed(cells):
    model = cells.parse("system g { module a { rules: : age > timestep : -> a a; } } a;")
    world = cells.world(model, pool_limit=100)
    world.develop(5)
    assert len(system(world, "g").sub) == 64
    assert world.warnings[0].message.startswith("the pool of system 'g' would grow to 128 cells, over its limit of 100")


def test_the_whole_world_has_a_cell_limit_too(cells):
    text = """system s { module a { rules: : age > timestep : -> a a; } } a;
    system main { } s s s s;"""
    world = cells.world(text, max_cells=100)
    world.develop(5)
    assert world._ncells <= 100
    assert any("over the world's 100 cells" in w.message for w in world.warnings)


def test_the_trace_shows_a_nested_system_as_its_own_pool(cells):
    world = cells.world("system s2 { module B() { } } B B; system s1 { module A() { } } A s2 A;")
    assert compact(world.root.sub.cells()[0]) == "s1::A s2::B s2::B s1::A"


def test_axioms_that_multiply_stop_at_the_world_limit(cells):
    text = """system leaf { module x { } } x x x x x x x x x x;
    system branch { } leaf leaf leaf leaf leaf leaf leaf leaf leaf leaf;
    system tree { } branch branch branch branch branch branch branch branch branch branch;"""
    world = cells.world(text, max_cells=300)
    assert world._ncells <= 300
    assert any("over the world's 300 cells" in w.message for w in world.warnings)
