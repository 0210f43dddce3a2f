"""Student stub: motor calibration, a linear duty ↔ wheel-speed fit per wheel and direction
(report II.A.1).

The dataclasses (LinearFit, Calibration) and the file reader/writer are shared with the reference:
`LinearFit.slope`, `LinearFit.intercept`, `LinearFit.r2`; `Calibration.left_forward`,
`Calibration.left_backward`, `Calibration.right_forward`, `Calibration.right_backward` (the
backward lines are fitted on points with v < 0 and d < 0).

Run it: ``mbot-lab check control.calibration``; ``mbot-lab calibrate --student control.calibration
--out calibration.toml`` (the duty sweep on the simulator, fitted with your code; without --student
the same sweep is fitted by the reference, to compare), then ``mbot-lab step-test --wheel 0.5
--calibration calibration.toml``.
"""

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
        LinearFit(slope=m, intercept=c, r2=R²) as floats; R² = 1 when all duties are equal
        (Σ(d − d̄)² = 0). Raise mbot_lab.errors.ConfigError when there are fewer than two
        distinct speeds.
    """
    raise NotImplementedError


def fit_calibration(duties, left_speeds, right_speeds) -> Calibration:
    """Fit the four lines of a duty sweep: for each wheel and each direction s = +1 (forward,
    duty > 0) and s = −1 (backward, duty < 0), use the points where sign(d) = s and that wheel
    turned in that direction, s·v > MOVING (the dead band and a wheel still turning the other way
    are left out), and call fit_line(v, d) on them.

    Args:
        duties: (N,) duties in [-1, 1]; left_speeds, right_speeds: (N,) steady speeds [m/s].
    Returns:
        Calibration(left_forward, left_backward, right_forward, right_backward).
    """
    raise NotImplementedError
