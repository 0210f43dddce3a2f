"""A correlative scan matcher (Olson 2009, "Real-time correlative scan matching"), vectorised.

Given a scan's beam endpoints in the robot frame, q_j = (u_j, v_j), a map and a guess pose
(x₀, y₀, θ₀), it searches a window of poses around the guess for the one whose endpoints land
best on the map's obstacles:

    S(x, y, θ) = Σ_j L(x + cos θ · u_j − sin θ · v_j,  y + sin θ · u_j + cos θ · v_j)

where L is a lookup table over the map's cells — here a likelihood field, log(z_hit · exp(−d²/2σ²)
+ z_rand) with d the distance to the nearest obstacle (`mbot_lab.slam.match_table`: the sensor
model's formula, built without the sensor model), with a σ wide enough that the guess lies in the
basin of the true pose.

The search is exhaustive, as in Olson's brute-force matcher and in Karto / slam_toolbox:

1. coarse: every heading θ₀ + k·Δθ within ±angular_window, and for each every translation on the
   map's cell lattice within ±linear_window. The endpoints are rotated once per heading and
   rounded to cells, so a translation is an integer shift of cell indices: (A, T, M) gathers,
   a block of headings at a time.
2. fine: around the best coarse pose, sub-cell translations and finer headings, read bilinearly.

Where the coarse optimum lies on the window's edge or fits badly, the true one may lie beyond
the window (a turn the odometry missed): with ``wide_linear_window`` / ``wide_angular_window`` the
coarse search runs again over that wider window, in coarser heading steps, before the fine one.

With a motion prior (Olson's eq. 3: the odometry's own uncertainty), the score of a pose is the
sum of its endpoints' table values and the log of a Gaussian around the guess,

    S'(x, y, θ) = S(x, y, θ) − ½ ((x − x₀)² + (y − y₀)²) / σ_xy² − ½ (θ − θ₀)² / σ_θ²,
    σ_xy = σ_xy,0 + k_xy · ‖δ‖,    σ_θ = σ_θ,0 + k_θ · |δθ|

with δ the odometry step since the last scan: a corridor, where S is flat along the walls, or a
turn, where half the scan sees walls the map has not met yet, keeps the odometry's pose instead of
sliding to the window's edge.

The result carries Olson's covariance estimate (the score-weighted spread of the fine window,
eq. 8–10 there, with p ∝ exp(S − S_max)), a measure of how sharp the match is. `SlamNode` uses the
match as the particle filter's proposal (scan-matched odometry), with the particle filter's own
action model and sensor model around it, so any student filter still plugs in.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from mbot_lab.geometry import Pose2D, wrap_angle
from mbot_lab.slam.match_table import bilinear, likelihood_table
from mbot_lab.slam.sensor_model import ScoreField
from mbot_lab.occupancy_grid import OccupancyGrid

__all__ = ["CoarseWindow", "MatcherParams", "Match", "ScanMatcher", "ScanMatchingProposal", "coarse_window",
           "log_prior", "match_scan", "matcher_table", "olson_covariance", "prior_std", "searched_window",
           "subsample"]


#: Endpoint reads per gather of the coarse search: its index array stays a few MB however wide
#: the window.
COARSE_BLOCK = 1 << 20


@dataclass(frozen=True)
class MatcherParams:
    """linear_window [m] / angular_window [rad]: half-widths of the search around the guess;
    angular_step [rad] of the coarse search; fine_steps: subdivisions of a coarse step in the fine
    search; sigma, max_distance [m]: the lookup table's likelihood field; max_points: endpoints
    used (evenly subsampled); min_points: fewer endpoints and the guess is returned unmatched.
    motion_prior: weigh the poses by the Gaussian around the guess (module docstring) of
    σ_xy = prior_xy + prior_xy_per_m · ‖δ‖ [m] and σ_θ = prior_theta + prior_theta_per_rad · |δθ|
    [rad], δ the odometry step (`prior_std`). wide_linear_window [m], wide_angular_window [rad]
    (None: none): where the coarse optimum lies on the window's edge, or fits badly (a mean
    endpoint table value below wide_below_score), the true one may lie beyond the window, so
    the coarse search is run again over this wider one, in steps of wide_angular_step [rad]."""

    linear_window: float = 0.4
    angular_window: float = 0.35
    angular_step: float = 0.0087  # 0.5°
    fine_steps: int = 5
    sigma: float = 0.1
    max_distance: float = 0.6
    max_points: int = 180
    min_points: int = 20
    motion_prior: bool = True
    prior_xy: float = 0.05
    prior_xy_per_m: float = 0.12
    prior_theta: float = 0.15
    prior_theta_per_rad: float = 0.3
    wide_linear_window: float | None = None
    wide_angular_window: float | None = None
    wide_angular_step: float = 0.0175  # 1°
    wide_below_score: float = -1.0


@dataclass(frozen=True)
class Match:
    """pose (3,) best pose; score: mean per-endpoint table value there; covariance (3, 3);
    matched: False when the scan had too few endpoints (pose = the guess); posterior: S' there
    (the endpoints' sum and the log motion prior: matches of one scan from two guesses compare
    by it)."""

    pose: np.ndarray
    score: float
    covariance: np.ndarray
    matched: bool
    posterior: float = float("nan")


def prior_std(params: MatcherParams, step) -> tuple[float, float] | None:
    """(σ_xy [m], σ_θ [rad]) of the motion prior for the odometry step `step` (dx, dy, dθ) in the
    robot frame, or None without a prior (module docstring). dθ may come unwrapped (as
    `Pose2D.relative_to` leaves it): the turn is its wrapped value, so a heading that crossed ±π
    between two scans widens the prior by the turn, not by 2π less it."""
    if not params.motion_prior:
        return None
    return (params.prior_xy + params.prior_xy_per_m * float(np.hypot(step[0], step[1])),
            params.prior_theta + params.prior_theta_per_rad * abs(wrap_angle(float(step[2]))))


def log_prior(dx: np.ndarray, dy: np.ndarray, dtheta: np.ndarray, prior) -> np.ndarray | float:
    """(…, A, T) log of the motion prior for headings offset by `dtheta` (…, A) and translations
    (…, T) from the guess (leading axes: several guesses at once); 0 without a prior."""
    if prior is None:
        return 0.0
    sxy, sth = prior
    return -0.5 * (((dx ** 2 + dy ** 2) / sxy ** 2)[..., None, :] + ((dtheta / sth) ** 2)[..., :, None])


def matcher_table(grid: OccupancyGrid, params: MatcherParams = MatcherParams()) -> ScoreField:
    """The matcher's lookup table of `grid`: the likelihood field of its σ (`match_table`)."""
    return likelihood_table(grid, params.sigma, params.max_distance)


class ScanMatcher:
    """The lookup table of one map, rebuilt when the map changes (`update`), and `match`."""

    def __init__(self, params: MatcherParams = MatcherParams()):
        self.params = params
        self.field: ScoreField | None = None

    def update(self, grid: OccupancyGrid) -> None:
        self.field = matcher_table(grid, self.params)

    def match(self, local_endpoints: np.ndarray, guess, prior=None) -> Match:
        return match_scan(self.field, local_endpoints, guess, self.params, prior)


@dataclass(frozen=True)
class CoarseWindow:
    """The coarse search's scores S (A, T) of every heading guess_θ + dtheta (A,) and every
    translation guess_xy + (dx, dy) (T,) [rad, m] around `guess` (3,), without a prior."""

    guess: np.ndarray
    dtheta: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    scores: np.ndarray

    def pose(self, flat_index: int) -> np.ndarray:
        """(3,) the pose of window cell `flat_index` (into scores.reshape(-1))."""
        a, t = np.unravel_index(flat_index, self.scores.shape)
        return self.guess + (self.dx[t], self.dy[t], self.dtheta[a])


def coarse_window(field: ScoreField, points: np.ndarray, guess: np.ndarray,
                  params: MatcherParams = MatcherParams()) -> CoarseWindow:
    """Step 1 of the search (module docstring): S of (M, 2) `points` at every heading within
    ±angular_window and every cell-lattice translation within ±linear_window of `guess`."""
    res = field.meters_per_cell
    table = field.table.reshape(-1)
    width = field.width + 2
    reach = int(np.ceil(params.linear_window / res))
    shifts = np.arange(-reach, reach + 1)
    dtheta = np.arange(-params.angular_window, params.angular_window + 1e-12, params.angular_step)
    cells = _cells(points, guess[:2], guess[2] + dtheta, field)            # (A, M, 2) float
    # endpoints clamped `reach` cells inside the table, so that every shift stays inside it
    # (an endpoint that far out scores as outside the map anyway)
    gx = np.clip(np.floor(cells[..., 0]), reach, field.width + 1 - reach).astype(np.int64)
    gy = np.clip(np.floor(cells[..., 1]), reach, field.height + 1 - reach).astype(np.int64)
    sx, sy = np.meshgrid(shifts, shifts, indexing="ij")
    sx, sy = sx.reshape(-1), sy.reshape(-1)                                 # (T,)
    flat = gy * width + gx                                                  # (A, M)
    offsets = (sy * width + sx)[None, :, None]
    scores = np.empty((dtheta.size, sx.size))
    block = max(1, COARSE_BLOCK // (sx.size * points.shape[0]))            # headings per gather
    for start in range(0, dtheta.size, block):
        rows = flat[start:start + block, None, :]
        scores[start:start + block] = table[rows + offsets].sum(axis=2)     # (A, T)
    return CoarseWindow(guess, dtheta, sx * res, sy * res, scores)


def searched_window(field: ScoreField, points: np.ndarray, centre: np.ndarray, params: MatcherParams,
                    optima: Callable[[CoarseWindow], tuple[np.ndarray, np.ndarray]]):
    """(window, posterior, best) of the coarse search (step 1) around `centre`: `optima(window)`
    gives the posterior over the window and the flat index of each optimum in it (an array, one
    per guess); where any optimum may lie beyond the window (`_needs_wider`), the search runs again
    over the wider window of the params (module docstring), if they have one."""
    window = coarse_window(field, points, centre, params)
    posterior, best = optima(window)
    if params.wide_linear_window or params.wide_angular_window:
        if any(_needs_wider(window, int(b), points.shape[0], params) for b in np.atleast_1d(best)):
            wide = replace(params, linear_window=params.wide_linear_window or params.linear_window,
                           angular_window=params.wide_angular_window or params.angular_window,
                           angular_step=params.wide_angular_step)
            window = coarse_window(field, points, centre, wide)
            posterior, best = optima(window)
    return window, posterior, best


def _needs_wider(window: CoarseWindow, flat_index: int, points: int, params: MatcherParams) -> bool:
    """Whether the optimum at window cell `flat_index` may lie beyond the window: it lies on the
    outermost heading or translation, or its `points` endpoints fit badly (their mean table value
    below wide_below_score)."""
    a, t = np.unravel_index(flat_index, window.scores.shape)
    reach = window.dx.max()
    return (a in (0, window.scores.shape[0] - 1)
            or max(abs(window.dx[t]), abs(window.dy[t])) >= reach - 1e-9
            or window.scores[a, t] < params.wide_below_score * points)


def subsample(points: np.ndarray, k: int) -> np.ndarray:
    """At most `k` of (M, 2) `points`, evenly spaced along the scan."""
    if points.shape[0] <= k:
        return points
    return points[np.linspace(0, points.shape[0] - 1, k).round().astype(int)]


def match_scan(field: ScoreField, local_endpoints: np.ndarray, guess,
               params: MatcherParams = MatcherParams(), prior=None) -> Match:
    """The best pose for `local_endpoints` (M, 2) on `field` near `guess` (3,) (module docstring);
    `prior`: (σ_xy, σ_θ) of the motion prior (`prior_std`), None for none."""
    guess = np.asarray(guess, dtype=float)
    points = subsample(np.asarray(local_endpoints, dtype=float).reshape(-1, 2), params.max_points)
    if field is None or points.shape[0] < params.min_points:
        return Match(guess.copy(), float("nan"), np.diag([1.0, 1.0, 1.0]), False)
    def optimum(window: CoarseWindow):
        scores = window.scores + log_prior(window.dx, window.dy, window.dtheta, prior)
        return scores, int(np.argmax(scores))

    window, _, best = searched_window(field, points, guess, params, optimum)
    coarse = window.pose(best)
    res = field.meters_per_cell

    # 2. fine: sub-cell shifts and headings around the coarse best, read bilinearly
    n = params.fine_steps
    offsets = np.linspace(-1.0, 1.0, 2 * n + 1)
    fine_headings = coarse[2] + offsets * params.angular_step
    dx, dy = np.meshgrid(offsets * res, offsets * res, indexing="ij")
    dx, dy = dx.reshape(-1), dy.reshape(-1)
    cells = _cells(points, coarse[:2], fine_headings, field)               # (A', M, 2)
    fx = cells[:, None, :, 0] + (dx / res)[None, :, None]
    fy = cells[:, None, :, 1] + (dy / res)[None, :, None]
    fine = bilinear(field, fx.astype(np.float32),
                    fy.astype(np.float32)).sum(axis=2, dtype=np.float64)                    # (A', T')
    posterior = fine + log_prior(coarse[0] + dx - guess[0], coarse[1] + dy - guess[1],
                                  fine_headings - guess[2], prior)
    a, t = np.unravel_index(int(np.argmax(posterior)), posterior.shape)
    best = np.array([coarse[0] + dx[t], coarse[1] + dy[t], wrap_angle(fine_headings[a])])
    covariance = olson_covariance(posterior, fine_headings, coarse[0] + dx, coarse[1] + dy, best)
    return Match(best, float(fine[a, t] / points.shape[0]), covariance, True, float(posterior[a, t]))


def _cells(points: np.ndarray, xy: np.ndarray, headings: np.ndarray,
           field: ScoreField) -> np.ndarray:
    """(A, M, 2) endpoints in padded-table cell coordinates, for the robot at `xy` and each heading."""
    c, s = np.cos(headings)[:, None], np.sin(headings)[:, None]
    u, v = points[None, :, 0], points[None, :, 1]
    inv = 1.0 / field.meters_per_cell
    x = (xy[0] - field.origin_x + c * u - s * v) * inv + 1.0
    y = (xy[1] - field.origin_y + s * u + c * v) * inv + 1.0
    return np.stack((x, y), axis=-1)


def olson_covariance(scores: np.ndarray, headings: np.ndarray, xs: np.ndarray, ys: np.ndarray,
                     best: np.ndarray) -> np.ndarray:
    """Olson's estimate: Σ p_k (x_k − x̄)(x_k − x̄)ᵀ over a window of poses (headings (A,) ×
    translations xs, ys (T,)), p ∝ exp(S − S_max) of its scores S (A, T), θ about best (3,):
    (3, 3). With scores (B, A, T) and best (B, 3), one (B, 3, 3) for each of B windows.

    The window is a product of headings and translations, so the moments are sums over the
    marginals of p (over T for θ, over A for x and y) and one (A, T) product for the θ–x, θ–y
    terms, not over (A·T, 3) poses."""
    batch = scores.reshape((-1,) + scores.shape[-2:])                          # (B, A, T)
    best = np.asarray(best, dtype=float).reshape(-1, 3)
    p = np.exp(batch - batch.max(axis=(1, 2), keepdims=True))
    p /= p.sum(axis=(1, 2), keepdims=True)
    theta = wrap_angle(headings[None, :] - best[:, 2:3])                       # (B, A)
    over_headings, over_translations = p.sum(axis=2), p.sum(axis=1)            # (B, A), (B, T)
    xy = np.column_stack((xs, ys))                                             # (T, 2)
    mean = np.column_stack((over_translations @ xy, (over_headings * theta).sum(axis=1)))  # (B, 3)
    second = np.empty((batch.shape[0], 3, 3))
    second[:, :2, :2] = np.einsum("bt,ti,tj->bij", over_translations, xy, xy)
    second[:, 2, 2] = (over_headings * theta ** 2).sum(axis=1)
    second[:, 2, :2] = np.einsum("ba,bat,ti->bi", theta, p, xy)
    second[:, :2, 2] = second[:, 2, :2]
    covariance = second - mean[:, :, None] * mean[:, None, :] + np.diag([1e-6, 1e-6, 1e-8])
    return covariance.reshape(scores.shape[:-2] + (3, 3))


class ScanMatchingProposal:
    """Scan-matched odometry for the particle filter's action model (the scan-matching proposal).

    At each scan the odometry step δ = o_{k−1}⁻¹ ⊕ o_k, applied to the previous estimate p_{k−1},
    is the guess; the matcher turns it into the matched pose p*_k, and the filter is handed the
    matched odometry chain

        m_k = m_{k−1} ⊕ (p_{k−1}⁻¹ ⊕ p*_k),     m_0 = o_0

    in place of (o_{k−1}, o_k): every particle moves by the matched step (the action model's
    noise, much smaller than odometry's, keeps the cloud around the match) and the sensor model
    weighs it as usual. GMapping's improved proposal does the same per particle; one match from
    the estimate is what makes 1000 particles affordable.
    """

    def __init__(self, params: MatcherParams = MatcherParams()):
        self.params = params
        self.chain: np.ndarray | None = None
        self.last: Match | None = None

    def step(self, prev_odometry, odometry, prev_pose, local_endpoints: np.ndarray,
             field: ScoreField) -> tuple[np.ndarray, np.ndarray]:
        """(m_{k−1}, m_k): the odometry pair to hand to `ParticleFilter.update`."""
        prev_odometry = np.asarray(prev_odometry, dtype=float)
        if self.chain is None:
            self.chain = prev_odometry.copy()
        moved = Pose2D.from_array(odometry).relative_to(Pose2D.from_array(prev_odometry))
        guess = Pose2D.from_array(prev_pose).compose(moved).as_array()
        prior = prior_std(self.params, (moved.x, moved.y, moved.theta))
        self.last = match_scan(field, local_endpoints, guess, self.params, prior)
        step = Pose2D.from_array(self.last.pose).relative_to(Pose2D.from_array(prev_pose))
        previous, self.chain = self.chain, Pose2D.from_array(self.chain).compose(step).as_array()
        return previous, self.chain
