"""The declared type and range of a number the user gives: a command-line option or a config value.

One `Range` says what a value may be and how to say it when it is not::

    >>> Range(int, min=1).problem(0)
    'must be an integer ≥ 1 (got 0)'
    >>> Range(float, min=0.0, max=1.0).problem(float("nan"))
    'must be a number in [0, 1] (got nan)'
    >>> Range(float, min=0.0, min_open=True).describe()
    'a finite number > 0'
    >>> Range(int, choices=(-1, 1)).problem(0)
    'must be -1 or 1 (got 0)'

Every number is finite (NaN and ±inf are never in a range): an infinite duration, seed or radius
has no meaning the robot could act on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Range"]


@dataclass(frozen=True)
class Range:
    """A number of `kind` (int or float) in [min, max] (an open end with min_open / max_open), or a
    value of `kind` (a str too) among `choices`."""

    kind: type = float
    min: float | None = None
    max: float | None = None
    min_open: bool = False
    max_open: bool = False
    choices: tuple | None = None

    def contains(self, value) -> bool:
        if isinstance(value, bool) or not isinstance(value, self.kind if self.kind is not float else (int, float)):
            return False
        if self.choices is not None:
            return value in self.choices
        if not math.isfinite(value):
            return False
        if self.min is not None and not (value > self.min if self.min_open else value >= self.min):
            return False
        return self.max is None or (value < self.max if self.max_open else value <= self.max)

    def describe(self) -> str:
        """'an integer ≥ 1', 'a number in (0, 0.5]', 'a finite number > 0', '-1 or 1'."""
        if self.choices is not None:
            names = [_show(c) for c in self.choices]
            return ", ".join(names[:-1]) + " or " + names[-1] if len(names) > 1 else names[0]
        noun = "an integer" if self.kind is int else "a number"
        if self.min is not None and self.max is not None:
            return (f"{noun} in {'(' if self.min_open else '['}{_number(self.min)}, "
                    f"{_number(self.max)}{')' if self.max_open else ']'}")
        if self.kind is float:
            noun = "a finite number"
        if self.min is not None:
            return f"{noun} {'>' if self.min_open else '≥'} {_number(self.min)}"
        if self.max is not None:
            return f"{noun} {'<' if self.max_open else '≤'} {_number(self.max)}"
        return noun

    def problem(self, value) -> str | None:
        """None when `value` is in the range, else 'must be <description> (got <value>)'."""
        if self.contains(value):
            return None
        return f"must be {self.describe()} (got {_show(value)})"

    def parse(self, text: str):
        """The number written in `text`; a ValueError with `problem`'s sentence when it is not one
        in the range (an int range takes only integers: '1.5' and '1e3' are refused)."""
        try:
            value = int(text) if self.kind is int else float(text)
        except ValueError:
            raise ValueError(f"must be {self.describe()} (got {text!r})") from None
        problem = self.problem(value)
        if problem:
            raise ValueError(problem)
        return value


def _number(value) -> str:
    """1, 0.5, nan, inf: as a user would write them ('0' for 0.0)."""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def _show(value) -> str:
    return _number(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else repr(value)
