"""Student stub: the odometry action model (report II.B.2.a, eqs. 8–11) on (N, 3) particles.

Poses and particles are [x m, y m, θ rad]; wrap every angle to (−π, π] with
`mbot_lab.geometry.wrap_angle`. The noise parameters are the fields of `ActionParams`:
`ActionParams.k1`, `ActionParams.k2`, `ActionParams.min_rotation_std`,
`ActionParams.min_translation_std`, `ActionParams.translation_threshold`,
`ActionParams.rotation_threshold`.

Run it: ``mbot-lab check slam.action_model``; ``mbot-lab replay LOG --mode action --student
slam.action_model`` (the particle filter driven by the action model alone, no sensor model: its
RMSE against the log's truth; the same command without --student runs the reference, to compare);
``mbot-lab tui --replay LOG --mode action --student slam.action_model`` to watch the particles
spread.
"""

from __future__ import annotations

import numpy as np

from mbot_lab.slam.action_model import ActionParams

__all__ = ["ActionParams", "motion_deltas", "robot_moved", "sample_action"]


def motion_deltas(prev_odometry, odometry, translation_threshold: float = 1e-4) -> tuple[float, float, float]:
    """(α, Δs, Δθ − α) between two (3,) odometry poses [x m, y m, θ rad]:

        α  = atan2(y' − y, x' − x) − θ      (8)
        Δs = √((x' − x)² + (y' − y)²)       (9)
        Δθ = θ' − θ                          (10)

    Δθ = wrap_angle(θ' − θ). When Δs < translation_threshold (a turn in place) return
    (0, Δs, Δθ). Otherwise α = wrap_angle(atan2(…) − θ); driving backwards (|α| > π/2): α becomes
    wrap_angle(α − π) (α − π alone can leave (−π, π]) and Δs becomes −Δs. The third value is
    wrap_angle(Δθ − α). All three are floats; both returned angles are wrapped to (−π, π].
    """
    raise NotImplementedError


def robot_moved(prev_odometry, odometry, params: ActionParams = ActionParams()) -> bool:
    """True when the translation √(Δx² + Δy²) exceeds params.translation_threshold or the rotation
    |wrap_angle(θ' − θ)| exceeds params.rotation_threshold (strictly greater)."""
    raise NotImplementedError


def sample_action(particles: np.ndarray, prev_odometry, odometry, rng: np.random.Generator,
                  params: ActionParams = ActionParams()) -> np.ndarray:
    """Propagate (N, 3) particles by noisy copies of the odometry motion (eq. 11); return a new array.

        x ← x + (Δs + ε₂) cos(θ + α + ε₁),  y ← y + (Δs + ε₂) sin(θ + α + ε₁)
        θ ← θ + α + ε₁ + (Δθ − α) + ε₃

    with (α, Δs, Δθ − α) = motion_deltas(prev_odometry, odometry, params.translation_threshold) and
    ε₁ ~ N(0, max(params.k1·|α|, params.min_rotation_std)²),
    ε₂ ~ N(0, max(params.k2·|Δs|, params.min_translation_std)²),
    ε₃ ~ N(0, max(params.k1·|Δθ − α|, params.min_rotation_std)²).
    Draw them with ONE call, ``rng.standard_normal((N, 3))``, columns ε₁, ε₂, ε₃ times their
    standard deviations: the same seed then gives the reference's particles exactly. The new θ is
    wrapped with wrap_angle. Do not change `particles` in place.
    If the robot did not move (robot_moved(prev_odometry, odometry, params) is False) return an
    unchanged copy and draw nothing.
    """
    raise NotImplementedError
