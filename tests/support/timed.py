"""Helpers for the timed L-system tests: the thesis's system (8.3), and programs from text."""

from __future__ import annotations

import pytest

import lsys_studio
from lsys_studio.develop.engines import timed_system

EQ_8_3 = """\
axiom: (A(1), 0);
(A(i), 1) : i > 0 -> (A(-i), 0) (B(i), 0);
(A(i), 1) : i <= 0 -> (B(i), 0) (A(-i), 0);
(B(i), 1) -> (A(i), 0);
"""


@pytest.fixture
def eq_8_3():
    return lsys_studio.load(EQ_8_3)


def timed(text: str):
    """The compiled timed system of a program text."""
    return timed_system(lsys_studio.load(text))
