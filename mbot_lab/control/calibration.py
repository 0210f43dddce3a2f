"""Motor calibration: a linear duty ↔ wheel-speed model per wheel and direction (report II.A.1).

A duty sweep gives pairs (duty d_i, steady wheel speed v_i). For each wheel and each direction of
rotation, ordinary least squares fits the feed-forward line

    d = m·v + c,     m = Σ(v−v̄)(d−d̄) / Σ(v−v̄)²,   c = d̄ − m·v̄,
    R² = 1 − Σ(d − m·v − c)² / Σ(d − d̄)²

on the points where the wheel turned (|v| above a small threshold: the dead band is not a line).
The wheel-speed controller uses d = m·v + c as its feed-forward term, the way the MBot firmware
stores slope and intercept per motor and direction. Speeds are wheel surface speeds [m/s].

Calibration files are TOML::

    [left.forward]
    slope = 1.43        # duty per m/s
    intercept = 0.052   # duty
    r2 = 0.9991
    ...
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from mbot_lab.config import read_toml
from mbot_lab.errors import ConfigError
from mbot_lab.ranges import Range

__all__ = ["LinearFit", "Calibration", "fit_line", "fit_calibration", "save_calibration",
           "load_calibration"]

MOVING = 1e-3  # [m/s] below this the wheel is taken as stopped (dead band)
FINITE = Range(float)  # a line's slope and intercept (a NaN would reach the motors as a duty)


@dataclass(frozen=True)
class LinearFit:
    """d = slope·v + intercept for one wheel and direction, v in m/s, d the duty."""

    slope: float
    intercept: float
    r2: float = 1.0

    def duty(self, speed: float) -> float:
        return self.slope * speed + self.intercept


@dataclass(frozen=True)
class Calibration:
    """Feed-forward lines for both wheels and both directions (backward lines have v, d < 0)."""

    left_forward: LinearFit
    left_backward: LinearFit
    right_forward: LinearFit
    right_backward: LinearFit

    def duty(self, side: str, speed: float) -> float:
        """Feed-forward duty for a wheel surface speed [m/s]; 0 for a zero speed."""
        if speed == 0.0:
            return 0.0
        if side == "left":
            line = self.left_forward if speed > 0 else self.left_backward
        else:
            line = self.right_forward if speed > 0 else self.right_backward
        return line.duty(speed)

    @classmethod
    def nominal(cls, max_speed: float = 0.662, dead_band: float = 0.08) -> "Calibration":
        """A symmetric model d = sign(v)·(dead_band + (1 − dead_band)·|v|/max_speed)."""
        slope = (1.0 - dead_band) / max_speed
        forward = LinearFit(slope, dead_band, 1.0)
        backward = LinearFit(slope, -dead_band, 1.0)
        return cls(forward, backward, forward, backward)


def fit_line(speeds, duties) -> LinearFit:
    """Least-squares d = m·v + c with its R² (see the module docstring). Needs ≥ 2 distinct speeds."""
    v = np.asarray(speeds, dtype=float)
    d = np.asarray(duties, dtype=float)
    if v.size < 2 or np.ptp(v) == 0.0:
        raise ConfigError("a calibration line needs at least two different wheel speeds")
    v_mean, d_mean = v.mean(), d.mean()
    slope = float(np.sum((v - v_mean) * (d - d_mean)) / np.sum((v - v_mean) ** 2))
    intercept = float(d_mean - slope * v_mean)
    total = float(np.sum((d - d_mean) ** 2))
    residual = float(np.sum((d - slope * v - intercept) ** 2))
    r2 = 1.0 - residual / total if total > 0 else 1.0
    return LinearFit(slope, intercept, r2)


def fit_calibration(duties, left_speeds, right_speeds) -> Calibration:
    """Fit the four lines from a sweep.

    Args:
        duties: (N,) duty of each sweep point, in [-1, 1], both signs.
        left_speeds, right_speeds: (N,) steady wheel surface speeds [m/s] (forward positive).
    """
    d = np.asarray(duties, dtype=float)
    lines = {}
    for side, speeds in (("left", np.asarray(left_speeds, float)), ("right", np.asarray(right_speeds, float))):
        for name, sign in (("forward", 1.0), ("backward", -1.0)):
            use = (np.sign(d) == sign) & (speeds * sign > MOVING)
            lines[f"{side}_{name}"] = fit_line(speeds[use], d[use])
    return Calibration(**lines)


def save_calibration(path: str | Path, calibration: Calibration) -> None:
    """Write the TOML calibration file (see the module docstring)."""
    lines = ["# mbot-lab motor calibration: duty = slope * speed[m/s] + intercept"]
    for key, fit in asdict(calibration).items():
        side, direction = key.split("_")
        lines.append(f"\n[{side}.{direction}]")
        lines += [f"{name} = {value!r}" for name, value in fit.items()]
    Path(path).write_text("\n".join(lines) + "\n")


def load_calibration(path: str | Path) -> Calibration:
    """Read a calibration file; a missing or malformed file is a ConfigError naming it."""
    path = Path(path)
    data = read_toml(path, "calibration file", " (run `mbot-lab calibrate`)")
    lines = {}
    for side in ("left", "right"):
        for direction in ("forward", "backward"):
            try:
                table = data[side][direction]
                fit = LinearFit(float(table["slope"]), float(table["intercept"]),
                                float(table.get("r2", math.nan)))
            except (KeyError, TypeError, ValueError):
                raise ConfigError(f"{path}: missing or bad [{side}.{direction}] slope/intercept") from None
            for name in ("slope", "intercept"):
                if problem := FINITE.problem(getattr(fit, name)):
                    raise ConfigError(f"{path}: [{side}.{direction}] {name} {problem}")
            lines[f"{side}_{direction}"] = fit
    return Calibration(**lines)
