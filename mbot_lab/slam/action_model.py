"""The odometry action model of the report (II.B.2.a, eqs. 8–11), sampled on (N, 3) particles.

Between two odometry poses (x, y, θ) → (x', y', θ') the motion is split into a rotation, a
translation and a second rotation:

    α   = atan2(y' − y, x' − x) − θ                       (8)
    Δs  = √((x' − x)² + (y' − y)²)                         (9)
    Δθ  = θ' − θ,   second rotation  Δθ − α               (10)

(driving backwards, |α| > π/2, is a negative Δs with α − π), and each particle moves by noisy copies

    x ← x + (Δs + ε₂) cos(θ + α + ε₁)
    y ← y + (Δs + ε₂) sin(θ + α + ε₁)                     (11)
    θ ← θ + α + ε₁ + (Δθ − α) + ε₃

with ε₁ ~ N(0, (k1·|α|)²), ε₂ ~ N(0, (k2·|Δs|)²), ε₃ ~ N(0, (k1·|Δθ − α|)²) (plus optional small
floors). When the robot did not move (Δs and Δθ below the thresholds) the particles are not moved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mbot_lab.geometry import wrap_angle

__all__ = ["ActionParams", "motion_deltas", "robot_moved", "sample_action"]


@dataclass(frozen=True)
class ActionParams:
    """Action model settings (eq. 11's noise).

    Generous rotation noise lets the filter absorb odometry's heading errors in the turns (tuned
    on the W18 drive-square log, whose golden replay asserts the result).

    Args:
        k1: rotation noise per radian turned [rad/rad].
        k2: translation noise per metre driven [m/m].
        min_rotation_std: the rotation noise's floor once the robot moved [rad].
        min_translation_std: the translation noise's floor once the robot moved [m].
        translation_threshold: below this translation [m] ...
        rotation_threshold: ... and this rotation [rad] the robot did not move.
    """

    k1: float = 0.15
    k2: float = 0.05
    min_rotation_std: float = 0.002
    min_translation_std: float = 0.002
    translation_threshold: float = 1e-4
    rotation_threshold: float = 1e-4


def motion_deltas(prev_odometry, odometry, translation_threshold: float = 1e-4) -> tuple[float, float, float]:
    """(α, Δs, Δθ − α) of eqs. 8–10 between two (3,) odometry poses; α = 0 for a turn in place."""
    x0, y0, t0 = (float(v) for v in prev_odometry)
    x1, y1, t1 = (float(v) for v in odometry)
    ds = float(np.hypot(x1 - x0, y1 - y0))
    dtheta = wrap_angle(t1 - t0)
    if ds < translation_threshold:
        return 0.0, ds, dtheta
    alpha = wrap_angle(np.arctan2(y1 - y0, x1 - x0) - t0)
    if abs(alpha) > np.pi / 2:  # driving backwards
        alpha = wrap_angle(alpha - np.pi)
        ds = -ds
    return alpha, ds, wrap_angle(dtheta - alpha)


def robot_moved(prev_odometry, odometry, params: ActionParams = ActionParams()) -> bool:
    """True when the odometry moved more than the thresholds."""
    x0, y0, t0 = (float(v) for v in prev_odometry)
    x1, y1, t1 = (float(v) for v in odometry)
    return (np.hypot(x1 - x0, y1 - y0) > params.translation_threshold
            or abs(wrap_angle(t1 - t0)) > params.rotation_threshold)


def sample_action(particles: np.ndarray, prev_odometry, odometry, rng: np.random.Generator,
                  params: ActionParams = ActionParams()) -> np.ndarray:
    """Propagate (N, 3) particles [x m, y m, θ rad] by the odometry motion; returns a new array.

    The particles are returned unchanged (a copy) when the robot did not move.
    """
    particles = np.asarray(particles, dtype=float)
    if not robot_moved(prev_odometry, odometry, params):
        return particles.copy()
    alpha, ds, rot2 = motion_deltas(prev_odometry, odometry, params.translation_threshold)
    n = particles.shape[0]
    std = np.array([max(params.k1 * abs(alpha), params.min_rotation_std),
                    max(params.k2 * abs(ds), params.min_translation_std),
                    max(params.k1 * abs(rot2), params.min_rotation_std)])
    noise = rng.standard_normal((n, 3)) * std
    heading = particles[:, 2] + alpha + noise[:, 0]
    step = ds + noise[:, 1]
    out = np.empty_like(particles)
    out[:, 0] = particles[:, 0] + step * np.cos(heading)
    out[:, 1] = particles[:, 1] + step * np.sin(heading)
    out[:, 2] = wrap_angle(heading + rot2 + noise[:, 2])
    return out
