"""The rubric (`grader/rubric.toml`, or a course's own file): stages, checks, points, thresholds,
visibility, hints and the limits of the student's process. Loading checks it against the checks
the grader implements, so a misspelt id is an error, not a silently missing line."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mbot_lab.config import read_toml
from mbot_lab.errors import ConfigError

__all__ = ["Rubric", "StageRubric", "CheckRubric", "load_rubric", "DEFAULT_RUBRIC"]

DEFAULT_RUBRIC = Path(__file__).resolve().parent / "rubric.toml"
VISIBILITIES = ("visible", "hidden")


@dataclass(frozen=True)
class CheckRubric:
    id: str
    name: str
    points: float
    visibility: str = "visible"
    threshold: Any = None
    hint: str = ""


@dataclass(frozen=True)
class StageRubric:
    name: str
    title: str
    checks: tuple[CheckRubric, ...]

    @property
    def max_score(self) -> float:
        return float(sum(c.points for c in self.checks))


@dataclass(frozen=True)
class Rubric:
    path: Path
    stages_by_name: dict[str, StageRubric]
    limits: dict[str, float] = field(default_factory=dict)

    @property
    def stages(self) -> list[str]:
        return list(self.stages_by_name)

    def stage(self, name: str) -> StageRubric:
        return self.stages_by_name[name]


def load_rubric(path: str | Path | None = None) -> Rubric:
    """Read and check a rubric file (default: the BotLab rubric beside this module)."""
    import grader.stages  # noqa: F401  (registers the checks)
    from grader.checks import CHECKS

    path = Path(path) if path else DEFAULT_RUBRIC
    data = read_toml(path, "rubric")
    unknown = sorted(set(data) - {"limits", "stages"})
    if unknown:
        raise ConfigError(f"{path}: unknown key {unknown[0]!r}; the keys are limits, stages")
    limits = data.get("limits", {})
    known_limits = {"call_timeout_s", "stage_cpu_s", "memory_gib", "processes", "seed"}
    for key, value in limits.items():
        if key not in known_limits:
            raise ConfigError(f"{path}: [limits] unknown key {key!r}; the keys are {', '.join(sorted(known_limits))}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
            raise ConfigError(f"{path}: [limits] {key} must be a non-negative number")
    stages = {}
    for name, table in data.get("stages", {}).items():
        if name not in CHECKS:
            raise ConfigError(f"{path}: unknown stage {name!r}; stages: {', '.join(sorted(CHECKS))}")
        checks = []
        for entry in table.get("checks", []):
            cid = entry.get("id")
            if cid not in CHECKS[name]:
                raise ConfigError(f"{path}: stage {name} has no check {cid!r}; checks: "
                                  f"{', '.join(sorted(CHECKS[name]))}")
            extra = sorted(set(entry) - {"id", "name", "points", "visibility", "threshold", "hint"})
            if extra:
                raise ConfigError(f"{path}: check {name}/{cid}: unknown key {extra[0]!r}")
            points = entry.get("points", 1)
            if isinstance(points, bool) or not isinstance(points, (int, float)) or points < 0:
                raise ConfigError(f"{path}: check {name}/{cid}: points must be a non-negative number")
            visibility = entry.get("visibility", "visible")
            if visibility not in VISIBILITIES:
                raise ConfigError(f"{path}: check {name}/{cid}: visibility must be visible or hidden")
            checks.append(CheckRubric(cid, str(entry.get("name", cid)), float(points), visibility,
                                      entry.get("threshold"), str(entry.get("hint", ""))))
        stages[name] = StageRubric(name, str(table.get("title", name)), tuple(checks))
    return Rubric(path, stages, dict(limits))
