"""A world's snapshot copies every cell through Cell.__deepcopy__'s quick path (plain numbers, lists and
tuples copied without a deepcopy call each): the copy is what deepcopy makes - independent of the original,
sharing the master, keeping the aliasing between slots and the links between cells."""

import copy

from lsys_studio.develop.cells.cell import Cell, Status


class Master:  # a stand-in for the compiled master: only its identity matters to the copy
    pass


def test_the_copy_is_deep_shares_the_master_and_keeps_aliasing_and_links():
    master = Master()
    parent = Cell(master, 1)
    child = Cell(master, 2, parent)
    shared = [1.0, 2.0]
    child.s = [0.5, 0.25, 3]
    child.E = ([], shared, (4.0, "x"))
    child.K = (1.0, 2.0)
    child.rates = shared  # the same list in two slots
    child.status = Status.ALIVE
    child.history = [[1.0], {"a": [2.0]}]  # nested: the general deepcopy
    memo = {}
    a, b = copy.deepcopy([parent, child], memo)
    assert a is not parent and b is not child and b.parent is a  # the link follows the copy
    assert a.master is master and b.master is master
    assert b.s == child.s and b.s is not child.s
    assert b.E == child.E and b.E[1] is not shared and b.rates is b.E[1]  # aliasing kept
    assert b.K is child.K  # a tuple of plain numbers is its own copy, as deepcopy has it
    assert b.E[2] is child.E[2] and b.status is Status.ALIVE
    assert b.history == child.history and b.history[1]["a"] is not child.history[1]["a"]
    child.s[0] = 9.0
    shared.append(3.0)
    assert b.s[0] == 0.5 and b.rates == [1.0, 2.0]  # independent of the original
