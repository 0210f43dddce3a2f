"""Student stub: motor calibration, a linear duty ↔ wheel-speed fit per wheel and direction
(report II.A.1). Reference: mbot_lab/control/calibration.py.

The dataclasses (LinearFit, Calibration) and the file reader/writer are shared with the reference."""

from __future__ import annotations

from mbot_lab.control.calibration import (Calibration, LinearFit, load_calibration,  # noqa: F401
                                          save_calibration)

__all__ = ["LinearFit", "Calibration", "fit_line", "fit_calibration", "save_calibration",
           "load_calibration"]

MOVING = 1e-3  # [m/s] below this the wheel is taken as stopped (dead band)


def fit_line(speeds, duties) -> LinearFit:
    """Least-squares feed-forward line d = m·v + c and its R².

        m = Σ(v−v̄)(d−d̄) / Σ(v−v̄)²,   c = d̄ − m·v̄,   R² = 1 − Σ(d − m·v − c)² / Σ(d − d̄)²

    Args:
        speeds: (N,) wheel surface speeds v [m/s].
        duties: (N,) duties d.
    Returns:
        LinearFit(slope=m, intercept=c, r2=R²). Raise mbot_lab.errors.ConfigError when there are
        fewer than two distinct speeds.
    """
    raise NotImplementedError


def fit_calibration(duties, left_speeds, right_speeds) -> Calibration:
    """Fit the four lines of a duty sweep: for each wheel and each direction (duty > 0 / < 0),
    use the points where that wheel turned in that direction (|v| > MOVING) and call fit_line.

    Args:
        duties: (N,) duties in [-1, 1]; left_speeds, right_speeds: (N,) steady speeds [m/s].
    Returns:
        Calibration(left_forward, left_backward, right_forward, right_backward).
    """
    raise NotImplementedError
