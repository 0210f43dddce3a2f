"""Checks: what one rubric line measures, and the tools checks share.

A check is a function ``check(ctx) -> Outcome`` registered under its stage (a component name) and
its id with `@check`. It calls the student's code through ``ctx.student`` (a module whose code
runs in the student's process, `mbot_lab.boundary`) and the reference through ``ctx.reference``
(here, trusted), and returns what it measured. Points, thresholds, visibility and hints come from
the rubric (`grader/rubric.toml`); ``ctx.threshold`` is this check's.

Two kinds of failure are the student's and become the check's feedback: a student function that
fails (`mbot_lab.errors.MbotLabError` — it raised, hung, died, returned the wrong shape: the
boundary's sentence names the file and line) and a value that differs from the reference (the
feedback names the function, the input small enough to paste into a REPL, the expected and the
returned value, and the stub's line that states the rule).
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field, is_dataclass, fields
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["Outcome", "Context", "check", "CHECKS", "differ", "show", "stub_rule", "compare_calls"]

CHECKS: dict[str, dict[str, Callable[["Context"], "Outcome"]]] = {}


@dataclass
class Outcome:
    """passed; fraction of the points earned (default: all or nothing); value: the measured figure;
    reference: the reference's figure on the same input or run; feedback: what to fix; skipped:
    the check does not apply to this run (no hidden cases given) and counts for nothing."""

    passed: bool
    value: Any = None
    reference: Any = None
    feedback: str = ""
    fraction: float | None = None
    skipped: bool = False


@dataclass
class Context:
    """What a check may use.

    Args:
        stage: the component being graded.
        student: the student's module of that component (its code in the student's process).
        registry: the registry with only that component the student's (for experiments).
        threshold: this check's threshold from the rubric (None when it has none).
        seed: the seed of this check's random inputs.
        cases: the hidden cases folder (None: none given).
        cache: results shared by the checks of one grading run (reference figures).
        tape: in a student edition, the reference's recorded answers (`grader.recorded.Tape`):
            ``reference``, ``memo`` and ``reference_time`` answer from it; while an edition is
            built, they record into it.
    """

    stage: str
    student: Any
    registry: Any
    threshold: Any = None
    seed: int = 0
    cases: Path | None = None
    cache: dict = field(default_factory=dict)
    tape: Any = None

    @property
    def reference(self):
        """The reference module of the stage's component (trusted, in this process; in an
        edition, its recorded answers)."""
        if self.tape is not None:
            return self.tape.reference
        return self.reference_of(self.stage)

    def reference_of(self, component: str):
        """The reference module of `component` (another stage's, for the inputs a check needs;
        compute such inputs inside `memo`, so that an edition has them recorded)."""
        from mbot_lab.components import reference_module

        return reference_module(component)

    def rng(self, salt: int = 0) -> np.random.Generator:
        return np.random.default_rng([self.seed, salt])

    def memo(self, key, compute: Callable[[], Any]) -> Any:
        """A reference figure computed once per grading run."""
        if self.tape is not None:
            return self.tape.memoized(key, compute)
        if key not in self.cache:
            self.cache[key] = compute()
        return self.cache[key]

    def reference_time(self, key: str, compute: Callable[[], Any]) -> Any:
        """A reference timing (numbers in seconds or ms), computed once per grading run; in an
        edition, the recorded one scaled to this machine (`grader.recorded`)."""
        if self.tape is not None:
            return self.tape.reference_time(key, compute)
        return self.memo(("time", key), compute)


def check(stage: str, name: str):
    """Register `fn` as check `name` of `stage`."""
    def register(fn):
        CHECKS.setdefault(stage, {})[name] = fn
        return fn
    return register


# -- comparing with the reference ------------------------------------------------------------------

def differ(a, b, tol: float = 1e-9) -> bool:
    """True when two results differ beyond `tol` (arrays, numbers, tuples, dataclasses, None)."""
    if a is None or b is None:
        return (a is None) != (b is None)
    if is_dataclass(a) and is_dataclass(b):
        return any(differ(getattr(a, f.name), getattr(b, f.name), tol) for f in fields(b))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)) and not (
            all(np.isscalar(x) for x in a) and all(np.isscalar(x) for x in b)):
        return len(a) != len(b) or any(differ(x, y, tol) for x, y in zip(a, b))
    try:
        x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    except (TypeError, ValueError):
        return a != b
    if x.shape != y.shape:
        return True
    return not np.allclose(x, y, rtol=tol, atol=tol, equal_nan=True)


def show(value, precision: int = 6) -> str:
    """A value as it could be typed into a REPL (short)."""
    if isinstance(value, np.ndarray):
        text = np.array2string(value, precision=precision, separator=", ", threshold=24)
        return f"np.array({text})"
    if isinstance(value, float):
        return f"{value:.{precision}g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(show(v, precision) for v in value) + ("," if len(value) == 1 else "") + ")"
    if isinstance(value, list):
        return "[" + ", ".join(show(v, precision) for v in value[:8]) + (", …" if len(value) > 8 else "") + "]"
    if is_dataclass(value):
        return f"{type(value).__name__}(" + ", ".join(
            f"{f.name}={show(getattr(value, f.name), precision)}" for f in fields(value)) + ")"
    return repr(value)


def stub_rule(component: str, function: str, marker: str) -> str:
    """The line of the stub's docstring for `function` that contains `marker` (the rule to read)."""
    import importlib

    try:
        obj: Any = importlib.import_module(f"assignments.{component}")
        for part in function.split("."):
            obj = getattr(obj, part)
        doc = inspect.getdoc(obj) or ""
    except (ImportError, AttributeError):
        return ""
    for line in doc.splitlines():
        if marker in line:
            return line.strip()
    return ""


def compare_calls(ctx: Context, function: str, cases: list[tuple[str, tuple, dict]], *,
                  tol: float = 1e-9, rule: str = "") -> Outcome:
    """Call `function` of the student and of the reference on each (label, args, kwargs); pass
    when every result agrees within `tol`. Feedback: the first case that differs."""
    student_fn = getattr(ctx.student, function)
    reference_fn = getattr(ctx.reference, function)
    for label, args, kwargs in cases:
        expected = reference_fn(*_copies(args), **_copies(kwargs))
        returned = student_fn(*_copies(args), **_copies(kwargs))
        if differ(returned, expected, tol):
            call = ", ".join([show(a) for a in args] + [f"{k}={show(v)}" for k, v in kwargs.items()])
            hint = stub_rule(ctx.stage, function, rule) if rule else ""
            return Outcome(False, f"differs on {label}", None,
                           f"{function}({call}) [{label}] returned {show(returned)}; expected "
                           f"{show(expected)}" + (f". The stub says: {hint}" if hint else ""))
    return Outcome(True, f"{len(cases)} cases agree", None, f"{function} agrees with the reference "
                   f"on {len(cases)} cases")


def _copies(value):
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, dict):
        return {k: _copies(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return tuple(_copies(v) for v in value)
    if isinstance(value, np.random.Generator):
        return np.random.Generator(_same_bits(value))
    return value


def _same_bits(rng: np.random.Generator):
    bits = type(rng.bit_generator)()
    bits.state = rng.bit_generator.state
    return bits
