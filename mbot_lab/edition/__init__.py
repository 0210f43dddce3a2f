"""Editions of the toolkit: the full one (every reference implementation) and a student edition.

A course hands students an edition built with ``mbot-lab edition student OUT`` (`build`): the
same project without the reference implementations of the withheld components — their modules
keep only the interface that the stubs import (parameter dataclasses, constants, result types);
every function and method a student writes raises `ReferenceWithheld` there (`strip`). The
student's components then run everywhere a reference would, and ``mbot-lab check`` compares them
with answers recorded from the reference when the edition was built (`grader.recorded`).

`WITHHELD` is the set of withheld components: empty in the full package, written by the builder
into the edition's copy of `_withheld.py`.
"""

from __future__ import annotations

from mbot_lab.edition._withheld import WITHHELD
from mbot_lab.errors import ComponentError

__all__ = ["WITHHELD", "ReferenceWithheld", "is_withheld", "withheld"]


class ReferenceWithheld(ComponentError):
    """A withheld reference implementation was called (in a student edition)."""


def is_withheld(component: str) -> bool:
    """True in a student edition for a component whose reference is not in it."""
    return component in WITHHELD


def withheld(component: str, qualname: str) -> ReferenceWithheld:
    """The error a withheld function raises: which file holds the student's version instead."""
    path = "assignments/" + component.replace(".", "/") + ".py"
    return ReferenceWithheld(
        f"{component}: the reference {qualname}() is not part of this edition; your version in "
        f"{path} runs instead (fill it in, then `mbot-lab check {component}`)")
