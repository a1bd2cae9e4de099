"""The cell model of thesis 9.2: statuses, the update algorithm of Figure 9-15, the actions of
Table 9-1, scope and state."""

import pytest

from lsys_studio.develop.cells import Status
from lsys_studio.develop.cells.cell import StatusError
from lsys_studio.develop.cells.trace import compact


def top(world):
    return world.root.sub.cells()[0]


def pool_text(world):
    return compact(top(world))


def test_status_moves_dormant_birth_alive_dead_and_age_grows_only_while_alive(cells):
    world, rec = cells.world("system s { module A() { rules: : age > 2 : -> B; } module B() { } } A();",
                             record=True, history=True)
    a = next(c for c in world.cells() if c.name == "s::A")
    assert a.history == [Status.DORMANT, Status.BIRTH, Status.ALIVE]
    world.develop(5)
    assert a.history == [Status.DORMANT, Status.BIRTH, Status.ALIVE, Status.DEAD]
    assert a.death == 2.0 and a.age_at(1.5) == 1.5 and a.age_at(4) == 2.0
    with pytest.raises(StatusError, match="cannot go from dead to alive"):
        a.set_status(Status.ALIVE)
    assert [n for n, *_ in rec.births] == ["root", "s", "s::A", "s::B"]


def test_master_cells_stay_dormant_while_instances_live(cells):
    world = cells.world("system s { module A(real x) { } } A(1) A(2);")
    masters = {id(c.master) for c in world.cells() if c.name == "s::A"}
    assert len(masters) == 1, "instances share their master's rules and geom"
    assert [c.params() for c in world.cells() if c.name == "s::A"] == [(1.0,), (2.0,)]


def test_rules_in_order_calculations_go_on_and_the_first_action_ends_the_turn(cells):
    text = """system s {
        module A(real x) { real y = 0; real after = 0;
          rules:
            : TRUE : x = x + 1;
            : TRUE : y = x * 10;
            : x > 2 : -> B(x, y, after);
            : TRUE : after = after + 1;
        }
        module B(real x, real y, real after) { }
    } A(0);"""
    world = cells.world(text, timestep=1)
    world.develop(2.5)
    a = next(c for c in world.cells() if c.name == "s::A")
    assert a.state() == {"x": 2.0, "y": 20.0, "after": 2.0}
    world.develop(3.5)
    b = next(c for c in world.cells() if c.name == "s::B")
    assert b.params() == (3.0, 30.0, 2.0), "calculations before the action ran; the one after it did not"


def test_all_cells_update_in_parallel_reading_the_state_before_the_update(cells):
    text = """system s { module A(real x) { rules: A(l) me : TRUE : x = l; } } A(1) A(2) A(3) A(4);"""
    world = cells.world(text, timestep=1)
    world.develop(1.5)
    assert [c.s[0] for c in world.cells() if c.name == "s::A"] == [1.0, 1.0, 2.0, 3.0]


def test_pool_changes_are_buffered_until_every_cell_has_acted(cells):
    # B sees A as its left neighbour during the update in which A replaces itself by two cells
    text = """system s {
        module A() { rules: : age >= 1 && age % 1 == 0 : -> X X; }
        module B() { real saw = 0; rules: A me : age > 0.5 && saw == 0 : saw = 1; X me : TRUE : saw = 2; }
        module X() { }
    } A() B();"""
    world = cells.world(text, timestep=1)
    world.develop(1.5)
    assert pool_text(world) == "s::X s::X s::B"
    b = next(c for c in world.cells() if c.name == "s::B")
    assert b.state()["saw"] == 1.0
    world.develop(2.5)
    assert b.state()["saw"] == 2.0, "the new neighbour is seen at the next update"


@pytest.mark.parametrize("action, after", [
    ("-> me", "s::A s::Z"),                   # 1. no action: the cell remains
    ("-> B(1)", "s::B(1) s::Z"),              # 2. the cell is replaced
    ("-> B(1) me B(2)", "s::B(1) s::A s::B(2) s::Z"),  # 3. new cells beside it, the cell remains
    ("->", "s::Z"),                          # 4. the cell is deleted
])
def test_the_four_actions_of_table_9_1(cells, action, after):
    text = f"system s {{ module A() {{ rules: : age > 0.5 && age < 0.6 : {action}; }} module B(real k) {{ }} " \
           f"module Z() {{ }} }} A() Z();"
    world = cells.world(text, timestep=0.25)
    world.develop(0.8)
    assert pool_text(world) == after


def test_me_with_arguments_is_a_new_instance_of_the_same_module(cells):
    world, rec = cells.world("system s { module A(real d) { rules: : age > d : -> me(d + 1); } } A(1);",
                             record=True)
    world.develop(7)
    assert [(b[1], b[3]) for b in rec.named("A")] == [(0.0, (1.0,)), (1.0, (2.0,)), (3.0, (3.0,)), (6.0, (4.0,))]


def test_names_resolve_from_the_current_scope_outwards(cells):
    # thesis 9.2.2.1: A in s1's rule is s1::A; s2 is found at the next level out
    text = """
    module I() { }
    system s2() { module A() { } } A();
    system s1() { module A() { rules: : age > 0.5 : -> A() s2 I; } } A();"""
    world = cells.world(cells.parse(text, system="s1"))
    world.develop(1)
    assert pool_text(world) == "s1::A s2::A I"


def test_scoped_names_reach_a_section_outside_the_current_nesting(cells):
    text = """system song() {
        system verse() { module v() { rules: : age > 1 : -> song::chorus(); } } v();
        system chorus() { module c() { } } c();
    } verse();"""
    world, rec = cells.world(text, record=True)
    world.develop(3)
    assert [(n, t) for n, t, _u, _p in rec.births] == [
        ("root", 0), ("song", 0), ("song::verse", 0), ("song::verse::v", 0), ("song::chorus", 1.0),
        ("song::chorus::c", 1.0)]


def test_children_read_their_enclosing_systems_state(cells):
    text = """real g = 7;
    system s(real k) { real hidden = k * 2;
        module A() { real seen = g + k + hidden; }
    } A();
    system main() { } s(3);"""
    world = cells.world(text)
    a = next(c for c in world.cells() if c.name == "s::A")
    assert a.state() == {"seen": 7 + 3 + 6}


def test_context_reads_a_neighbours_public_state(cells):
    text = """system s {
        module A(real x) { real got = 0; rules: B(y, z) me C(w) : got == 0 : got = y * 100 + z * 10 + w; }
        module B(real y, real z) { } module C(real w) { }
    } B(1, 2) A(0) C(3);"""
    world = cells.world(text, timestep=1)
    world.develop(1.5)
    assert next(c for c in world.cells() if c.name == "s::A").state()["got"] == 123


def test_integer_state_is_truncated_like_c(cells):
    world = cells.world("system s { module A(integer p) { integer a = 2.7; integer b = -2.7; } } A(5.9);")
    a = next(c for c in world.cells() if c.name == "s::A")
    assert a.state() == {"p": 5.0, "a": 2.0, "b": -2.0}


def test_strings_are_passed_on_and_compared(cells):
    text = """system s {
        module A(string label) { rules: : label == "go" && age > 0.5 : -> B(label); }
        module B(string label) { }
    } A("go") A("stay");"""
    world = cells.world(text)
    world.develop(1)
    assert pool_text(world) == 's::B("go") s::A("stay")'


def test_vectors_have_components_and_rates(cells):
    text = """system s { module P(vector position) { real r = x(position) + y(position) + z(position);
        rules: : TRUE : rate position = vec(1, 2, 3); } } P(vec(1, 1, 1));"""
    world = cells.world(text)
    p = next(c for c in world.cells() if c.name == "s::P")
    assert p.state()["r"] == 3.0
    world.develop(2.5)
    assert p.state()["position"] == pytest.approx((3.0, 5.0, 7.0), abs=1e-9)


def test_random_draws_are_repeatable_for_a_seed(cells):
    text = "system s { module A() { real v = random(0, 1); real k = random_s(0, 1); } } A() A();"

    def values(seed):
        return [c.state()["v"] for c in cells.world(text, seed=seed).cells() if c.name == "s::A"]

    assert values(3) == values(3) != values(4)
    ks = [c.state()["k"] for c in cells.world(text, seed=3).cells() if c.name == "s::A"]
    assert ks[0] == ks[1], "a keyed draw depends on the module and its parameters only"


def test_a_system_cannot_be_put_inside_itself_at_run_time(cells):
    from lsys_studio.errors import EvaluationError

    text = """system s1 { module A() { rules: : age > 0.5 : -> s2; } } A();
    system s2 { module B() { rules: : age > 0.5 : -> s1; } } B();
    system main { } s1;"""
    world = cells.world(text)
    with pytest.raises(EvaluationError, match="would put system 's1' inside itself"):
        world.develop(3)
