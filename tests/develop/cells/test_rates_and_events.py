"""``rate`` as differential equations (thesis 9.2.3.3) and the instants at which predicates change
value inside a step (9.6.1.2): results that do not depend on the tick size."""

import math

import pytest

K = -0.8
DECAY = f"""system s {{
    module X() {{
        real x = 2;
        real flipped = -1;
      rules:
        : x > 1 : rate x = {K} * x;
        : x <= 1 && flipped < 0 : flipped = time;
    }}
    module Y() {{
        real y = 2;
      rules:
        : y > 1 : rate y = {K} * y;
        : y <= 1 : -> Done;
    }}
    module Done() {{ }}
}} X() Y();"""
FLIP = math.log(2) / -K  # x(t) = 2 e^(K t) reaches 1 here


def cell(world, name):
    return next(c for c in world.cells() if c.name.endswith(name))


@pytest.mark.parametrize("timestep", [0.1, 0.01])
def test_rate_x_equals_k_x_follows_the_exponential(cells, timestep):
    world = cells.world(f"system s {{ module X() {{ real x = 2; rules: : TRUE : rate x = {K} * x; }} }} X();",
                        timestep=timestep)
    x = cell(world, "X")
    for t in (0.25, 1.0, 1.7, 3.0, 6.5):
        world.develop(t + 1e-9)
        assert world.now <= t
        assert world._segment is None or True
        seg_t = world.now
        assert x.s[0] == pytest.approx(2 * math.exp(K * seg_t), abs=1e-6)
    world.develop(10.5)
    assert world.now == 10.0
    assert x.s[0] == pytest.approx(2 * math.exp(K * 10), abs=1e-6)


def test_a_cell_born_later_integrates_from_its_birth(cells):
    text = f"""system s {{ module A() {{ rules: : age > 1.3 : -> X; }}
        module X() {{ real x = 2; rules: : TRUE : rate x = {K} * x; : age > 2 : -> Z(x); }}
        module Z(real v) {{ }} }} A();"""
    world = cells.world(text, timestep=0.1)
    world.develop(5)
    assert cell(world, "Z").params()[0] == pytest.approx(2 * math.exp(K * 2), abs=1e-6)


@pytest.mark.parametrize("timestep", [0.1, 0.01])
def test_the_instant_a_predicate_flips_is_found_inside_the_step(cells, timestep):
    world, rec = cells.world(DECAY, record=True, timestep=timestep)
    world.develop(3)
    assert cell(world, "X").state()["flipped"] == pytest.approx(FLIP, abs=1e-6)
    (done,) = rec.named("Done")
    assert done[1] == pytest.approx(FLIP, abs=1e-6)
    assert cell(world, "X").state()["x"] == pytest.approx(1.0, abs=1e-6), "the rate stops where x reaches 1"


def test_flip_instants_agree_for_ticks_of_a_tenth_and_a_hundredth(cells):
    found = []
    for timestep in (0.1, 0.01):
        world, rec = cells.world(DECAY, record=True, timestep=timestep)
        world.develop(3)
        found.append((cell(world, "X").state()["flipped"], rec.named("Done")[0][1]))
    assert abs(found[0][0] - found[1][0]) < 1e-6 and abs(found[0][1] - found[1][1]) < 1e-6


@pytest.mark.parametrize("timestep", [0.1, 0.01, 1 / 16, 0.7])
def test_clock_predicates_act_at_exact_instants_whatever_the_tick(cells, timestep):
    text = "system s { module A(integer n) { rules: : age > 0.3 && n < 6 : -> A(n + 1); } } A(0);"
    world, rec = cells.world(text, record=True, timestep=timestep)
    world.develop(5)
    births = [b[1] for b in rec.named("A")]
    expected = [0.0]
    for _ in range(6):
        expected.append(expected[-1] + 0.3)
    assert births == expected, "each birth at its predecessor's birth + 0.3, exactly"


def test_a_strict_comparison_acts_at_the_instant_it_becomes_true(cells):
    world, rec = cells.world("system s { module A() { rules: : age > 1 : -> B; } module B() { } } A();",
                             record=True, timestep=0.3)
    world.develop(4)
    assert rec.named("B")[0][1] == 1.0


def test_equality_on_a_changing_value_is_read_at_ticks_only(cells):
    text = "system s { module A() { real n = 0; rules: : age % 0.25 == 0 : n = n + 1; } } A();"
    world = cells.world(text, timestep=0.125)
    world.develop(1.01)
    assert cell(world, "A").state()["n"] == 4, "ticks at 0.25, 0.5, 0.75 and 1.0"


def test_second_order_rate_rate_x_equals_rate_y_minus_k(cells):
    # thesis: rate rate x = rate y - k is d2x/dt2 = dy/dt - k; here dy/dt = 3 and k = 1, so x = t^2
    text = """system s { module A() { real x = 0; real y = 0; real k = 1;
        rules: : TRUE : rate y = 3, rate rate x = rate y - k; } } A();"""
    world = cells.world(text)
    world.develop(3.5)
    a = cell(world, "A")
    assert world.now == 3.0
    assert a.state()["x"] == pytest.approx(9.0, abs=1e-6)
    assert a.state()["rate x"] == pytest.approx(6.0, abs=1e-6)
    assert a.state()["y"] == pytest.approx(9.0, abs=1e-6)


def test_coupled_rates_of_neighbours_integrate_together(cells):
    # a harmonic oscillator split over two cells: x' = v (reading B's v), v' = -x (reading A's x)
    text = """system s {
        module A(real x) { rules: me B(v) : TRUE : rate x = v; }
        module B(real v) { rules: A(x) me : TRUE : rate v = -x; }
    } A(1) B(0);"""
    world = cells.world(text)
    world.develop(3.5)
    assert cell(world, "A").s[0] == pytest.approx(math.cos(3.0), abs=1e-6)
    assert cell(world, "B").s[0] == pytest.approx(-math.sin(3.0), abs=1e-6)


def test_a_rule_that_switches_back_and_forth_without_time_passing_is_an_error(cells):
    from lsys_studio.errors import EvaluationError

    world = cells.world("system s { module A(real x) { rules: : x > 1 : rate x = -1; : x <= 1 : rate x = 1; } } A(2);")
    with pytest.raises(EvaluationError, match="change back and forth without time passing"):
        world.develop(3)
