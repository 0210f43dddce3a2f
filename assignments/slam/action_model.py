"""Student stub: the odometry action model (report II.B.2.a, eqs. 8–11) on (N, 3) particles."""

from __future__ import annotations

import numpy as np

from mbot_lab.slam.action_model import ActionParams

__all__ = ["ActionParams", "motion_deltas", "robot_moved", "sample_action"]


def motion_deltas(prev_odometry, odometry, translation_threshold: float = 1e-4) -> tuple[float, float, float]:
    """(α, Δs, Δθ − α) between two (3,) odometry poses [x m, y m, θ rad]:

        α  = atan2(y' − y, x' − x) − θ      (8)
        Δs = √((x' − x)² + (y' − y)²)       (9)
        Δθ = θ' − θ                          (10)

    All angles wrapped to (−π, π]. α = 0 when Δs < translation_threshold (a turn in place).
    Driving backwards (|α| > π/2): use α − π and a negative Δs.
    """
    raise NotImplementedError


def robot_moved(prev_odometry, odometry, params: ActionParams = ActionParams()) -> bool:
    """True when the translation exceeds params.translation_threshold or the rotation exceeds
    params.rotation_threshold."""
    raise NotImplementedError


def sample_action(particles: np.ndarray, prev_odometry, odometry, rng: np.random.Generator,
                  params: ActionParams = ActionParams()) -> np.ndarray:
    """Propagate (N, 3) particles by noisy copies of the odometry motion (eq. 11); return a new array.

        x ← x + (Δs + ε₂) cos(θ + α + ε₁),  y ← y + (Δs + ε₂) sin(θ + α + ε₁)
        θ ← θ + α + ε₁ + (Δθ − α) + ε₃

    ε₁ ~ N(0, max(k1|α|, min_rotation_std)²), ε₂ ~ N(0, max(k2|Δs|, min_translation_std)²),
    ε₃ ~ N(0, max(k1|Δθ − α|, min_rotation_std)²), one draw per particle from `rng`.
    If the robot did not move (robot_moved is False) return an unchanged copy.
    """
    raise NotImplementedError
