"""The component registry: each BotLab component resolves to the reference or the student's version.

A component is named after its module below `mbot_lab/` (``slam.action_model`` is
`mbot_lab/slam/action_model.py`); its student stub has the same path below `assignments/`. The set
of components is the set of stubs: adding `assignments/planning/astar.py` registers
``planning.astar``.

Student code runs behind one boundary (`mbot_lab.boundary`): by default in a process of its own,
so that nothing it does — raise, ``sys.exit``, ``os._exit``, loop forever, print, return the
wrong shape — takes the command down or goes unexplained; every failure is one sentence naming the
component, the student's file and line and the function (an unfilled stub: the function to
write). ``isolation="in-process"`` runs it in this process behind the same guard (for a debugger;
no watchdog then).
"""

from __future__ import annotations

import hashlib
import contextlib
import importlib
import importlib.util
import inspect
import pkgutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Iterable, Mapping

import assignments
from mbot_lab.config import read_toml
from mbot_lab.edition import WITHHELD, is_withheld
from mbot_lab.boundary.guard import failure, guarded, short_path
from mbot_lab.errors import ComponentError, ConfigError

ASSIGNMENTS_DIR = Path(assignments.__file__).resolve().parent
PROJECT_FILE = "mbot-lab.toml"


def component_names() -> list[str]:
    """Every component that has a stub in `assignments/`, sorted (e.g. ``slam.action_model``)."""
    names = []
    for info in pkgutil.walk_packages(assignments.__path__, prefix="assignments."):
        if not info.ispkg:
            names.append(info.name.removeprefix("assignments."))
    return sorted(names)


def describe(name: str) -> str:
    """The first line of the reference module's docstring."""
    doc = reference_module(name).__doc__ or ""
    return doc.strip().splitlines()[0] if doc.strip() else name


def reference_module(name: str) -> ModuleType:
    _check_name(name)
    return importlib.import_module(f"mbot_lab.{name}")


def stub_path(name: str, root: Path | None = None) -> Path:
    """Where the student's file for a component lives (below `root`, default `assignments/`)."""
    relative = Path(*name.split(".")).with_suffix(".py")
    if root is None:
        return ASSIGNMENTS_DIR / relative
    root = Path(root)
    nested = root / "assignments" / relative
    return nested if nested.exists() or not (root / relative).exists() else root / relative


def public_api(module: ModuleType) -> dict[str, Any]:
    """The names a component offers: its ``__all__``, or its public functions and classes."""
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n, obj in vars(module).items()
                 if not n.startswith("_") and (inspect.isfunction(obj) or inspect.isclass(obj))
                 and getattr(obj, "__module__", None) == module.__name__]
    return {n: getattr(module, n) for n in names}


@dataclass(frozen=True)
class Registry:
    """Which components run the student's code, and where the student's files are.

    Args:
        student: component names that use the student's version.
        submission: a directory holding the student's files (`slam/action_model.py` or
            `assignments/slam/action_model.py`); default: this checkout's `assignments/`.
        isolation: "process" (the student's code in a process of its own) or "in-process".
        limits: the student process's limits (`mbot_lab.boundary.sandbox.Limits`).
        timeouts: seconds one call of a component may take (default 10 s).
        output: where the student's prints go (None: stderr; a file path).
    """

    student: frozenset[str] = frozenset()
    submission: Path | None = None
    isolation: str = "process"
    limits: Any = None
    timeouts: Mapping[str, float] = field(default_factory=dict)
    output: str | None = None
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_spec(cls, spec: str | Iterable[str] | None = None, submission: str | Path | None = None,
                  project_file: str | Path | None = None, *, isolation: str = "process") -> "Registry":
        """Build from ``--student NAME[,NAME]|all`` and mbot-lab.toml (see `PROJECT_KEYS`).

        The ``[components]`` table maps a component to ``"student"`` or ``"reference"``; the
        command line adds to it. ``[timeouts]`` gives the seconds one call of a component may take.
        """
        chosen: set[str] = set()
        timeouts: dict[str, float] = {}
        path = Path(project_file) if project_file else Path.cwd() / PROJECT_FILE
        if path.exists():
            table, root, timeouts = _read_project_file(path)
            chosen |= {n for n, v in table.items() if v == "student"}
            submission = submission or root
        if spec:
            items = spec.split(",") if isinstance(spec, str) else list(spec)
            for item in (s.strip() for s in items):
                if item == "all":
                    chosen |= set(component_names())
                elif item:
                    _check_name(item)
                    chosen.add(item)
        # resolved: the student's process does not share this one's working directory
        return cls(frozenset(chosen), Path(submission).resolve() if submission else None, isolation=isolation,
                   timeouts=timeouts)

    def __post_init__(self) -> None:
        # a student edition has no reference for its withheld components: the student's runs
        object.__setattr__(self, "student", frozenset(self.student) | WITHHELD)

    def is_student(self, name: str) -> bool:
        return name in self.student

    def load(self, name: str) -> ModuleType:
        """The module that implements component `name` for this run."""
        if name not in self._cache:
            if not self.is_student(name):
                self._cache[name] = reference_module(name)
            elif self.isolation == "process":
                self._cache[name] = self.process.load(name)
            else:
                self._cache[name] = _StudentModule(name, _import_student(name, self.submission))
        return self._cache[name]

    @property
    def process(self):
        """The student's process (started at the first call), for isolation="process"."""
        process = self._cache.get("__process__")
        if process is None:
            from mbot_lab.boundary.client import StudentProcess
            from mbot_lab.boundary.sandbox import Limits

            process = self._cache["__process__"] = StudentProcess(
                self.student, self.submission, self.limits or Limits(), dict(self.timeouts),
                self.output)
        return process

    def describe(self) -> dict[str, str]:
        """{component: "student" | "reference"} of every component (which code runs)."""
        return {n: "student" if self.is_student(n) else "reference" for n in component_names()}

    def close(self) -> None:
        """End the student's process, if one was started."""
        process = self._cache.pop("__process__", None)
        if process is not None:
            process.close()
        self._cache.clear()


REFERENCE = Registry()


def reference_behind_boundary(components: Iterable[str], root: str | Path, like: Registry = REFERENCE) -> Registry:
    """A registry that runs the reference of `components` as if it were the student's: copied
    into the scratch folder `root` and run behind the same boundary (isolation and limits) as
    `like`, so a timing ratio to the student's code compares like with like."""
    import shutil

    root = Path(root)
    for name in components:
        _check_name(name)
        target = root / Path(*name.split(".")).with_suffix(".py")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(reference_module(name).__file__, target)
    return Registry(frozenset(components), root, isolation=like.isolation, limits=like.limits)


def _check_name(name: str) -> None:
    known = component_names()
    if name not in known:
        raise ConfigError(f"unknown component {name!r}; components: {', '.join(known)}")


#: The keys of mbot-lab.toml: where the student's files are, which components are theirs, and
#: how long one call of a component may take.
PROJECT_KEYS = ("submission", "components", "timeouts")


def _read_project_file(path: Path) -> tuple[dict[str, str], str | None, dict[str, float]]:
    data = read_toml(path, "project file")
    unknown = sorted(set(data) - set(PROJECT_KEYS))
    if unknown:
        raise ConfigError(f"{path}: unknown key {unknown[0]!r}; the keys are {', '.join(PROJECT_KEYS)}")
    table = data.get("components", {})
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: components must be a table of component = \"student\"")
    for name, value in table.items():
        _check_name(name)
        if value not in ("student", "reference"):
            raise ConfigError(f"{path}: [components] {name} must be \"student\" or \"reference\"")
        if value == "reference" and is_withheld(name):
            raise ConfigError(f"{path}: [components] {name} cannot be \"reference\": its reference is not "
                              "part of this edition (your version always runs)")
    timeouts = data.get("timeouts", {})
    if not isinstance(timeouts, dict):
        raise ConfigError(f"{path}: timeouts must be a table of component = seconds")
    for name, value in timeouts.items():
        _check_name(name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 \
                or value == float("inf"):
            raise ConfigError(f"{path}: [timeouts] {name} must be a positive number of seconds")
    root = data.get("submission")
    if root is not None:
        if not isinstance(root, str):
            raise ConfigError(f"{path}: submission must be a directory name")
        root = str((path.parent / root).resolve())
    return table, root, {k: float(v) for k, v in timeouts.items()}


def _import_student(name: str, submission: Path | None) -> ModuleType:
    path = stub_path(name, submission)
    if submission is None:
        return importlib.import_module(f"assignments.{name}")
    if not path.exists():
        raise ComponentError(f"student component {name}: {path} does not exist")
    tag = hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:8]
    module_name = f"_submission_{tag}.{name}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    try:
        sys.modules[module_name] = module
        with contextlib.redirect_stdout(sys.stderr):
            spec.loader.exec_module(module)
    except BaseException as exc:  # noqa: B036 - sys.exit at import is the student's too
        sys.modules.pop(module_name, None)
        if isinstance(exc, SyntaxError):
            raise ComponentError(f"student component {name}: {short_path(path)} cannot be imported: "
                                 f"SyntaxError at line {exc.lineno}: {exc.msg}") from None
        problem = str(failure(name, "import", str(path), exc)).split(" import() in ", 1)[-1]
        raise ComponentError(f"student component {name}: importing {problem}") from None
    return module


class _StudentModule(ModuleType):
    """A student's module whose public functions and classes report their failures as sentences."""

    def __init__(self, name: str, module: ModuleType):
        super().__init__(module.__name__, module.__doc__)
        self.__component__ = name
        self.__file__ = getattr(module, "__file__", None)
        self._module = module
        reference = public_api(reference_module(name))
        for attr, obj in vars(module).items():
            if attr in reference and (inspect.isfunction(obj) or inspect.isclass(obj)):
                obj = _guard(name, self.__file__, obj)
            setattr(self, attr, obj)


def _guard(component: str, path: str | None, obj: Any) -> Any:
    if inspect.isclass(obj):
        methods = {attr: guarded(component, path, f"{obj.__name__}.{attr}", fn)
                   for attr, fn in vars(obj).items()
                   if inspect.isfunction(fn) and (not attr.startswith("_") or attr == "__init__"
                                                  or attr == "__call__")}
        return type(obj.__name__, (obj,), {**methods, "__module__": obj.__module__,
                                           "__doc__": obj.__doc__})
    return guarded(component, path, obj.__name__, obj)
