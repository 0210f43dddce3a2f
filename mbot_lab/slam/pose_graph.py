"""A pose graph over the key frames of a building-scale log, closed where the robot came back
(Lu & Milios 1997; the scan chains and loop closures of Karto / slam_toolbox), run once the log
has been replayed.

The particle filter (`mbot_lab.nodes.slam_node`) keeps one map, shared by its particles. Where a
step of its went wrong (it "snapped": a scan matched 0.3–1.5 m off its neighbours, onto an old
part of the map), the error stays in every later pose, and the map around it bends; a robot that
returns localises against the bent map, so no later scan undoes it. The graph keeps what the
filter did well and takes out what it did not:

* nodes: the filter's estimate X_k = (x_k, y_k, θ_k) at every processed scan k, with the scan's
  endpoints in the robot frame;
* filter edges (k − 1, k): the filter's own step, locally the most precise measurement there is
  (it matched against the whole map);
* chain edges (k − 1, k): scan k matched (`match_scan`) against the endpoints of the last
  ``chain_scans`` scans drawn at their chained poses F, from F_{k−1} moved by the odometry's step
  or by the filter's, whichever posterior is higher (a max-mixture of the two motion priors) —
  the robot's motion as the scans alone see it, never pulled onto an old map;
* loop edges (j, k): scan k matched (no prior, ±loop window) against the scans of nodes j ± w at
  the filter's poses, j an older node (k − j ≥ loop_gap) within loop_radius of node k, one j per
  pass through the place, where the endpoints fit (mean table value ≥ min_score), the match is
  sharp (Olson's σ_xy ≤ max_std) and it agrees with the filter's poses (within confirm_gate):
  a confirmation that the filter's map held there, whose measurement is then the filter's own
  relative pose (the more precise one). A match that disagrees is left out: on the logs of the
  family it is a false match as often as not, and a lone one bends the graph more than the filter
  ever did.

The graph is solved twice: chain and loop edges alone (robustly), then with every filter step
that agrees with that solution (within filter_gate) in place of its chain edge, the chain edge
standing in for the rest. A snap is such a rest: the chain's step replaces it, and the loop
edges on either side spread the correction the filter made in one step over the steps before
it. Where every filter step agrees, the result is the filter's own trajectory, unchanged.

For an edge (i, j, z), z the measured pose of j in i's frame, the error of the poses is

    e_ij = ( R_z^T (R_i^T (t_j − t_i) − t_z),  wrap(θ_j − θ_i − θ_z) )                      (1)

and the poses minimise Σ ρ(e_ijᵀ Ω_ij e_ij), Ω = diag(σ_xy⁻², σ_xy⁻², σ_θ⁻²), by Gauss–Newton
with node 0 held where it is (the gauge). The first solve's ρ is Cauchy's, ρ(s) = c² log(1 + s/c²)
(iteratively reweighted edges, w = 1 / (1 + s / c²): a wrong chain edge pulls with a bounded
force); the second's is least squares (every edge in it has been checked).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sparse
from scipy.sparse.linalg import spsolve

from mbot_lab.geometry import Pose2D, relative_poses, wrap_angle
from mbot_lab.occupancy_grid import OccupancyGrid
from mbot_lab.slam.match_table import likelihood_table
from mbot_lab.slam.scan_matcher import MatcherParams, match_scan, prior_std
from mbot_lab.slam.sensor_model import ScoreField

__all__ = ["ClosedGraph", "Edges", "GraphParams", "chain_poses", "close_loops", "edge_errors", "find_loops",
           "optimize", "scans_table", "confirmations"]


@dataclass(frozen=True)
class GraphParams:
    """chain: the chain edges' search (its motion prior: the key frames' odometry error, as the
    building preset's matcher); chain_scans: scans in a chain edge's submap; same_guess (m,
    rad): odometry this near the filter's step adds no second chain match; loop: the loop
    edges' search; loop_radius [m], loop_gap [key frames], loop_every (one node in so many looks
    for loops), loop_scans (± around the old node); meters_per_cell [m] of the submaps, which
    keep the endpoints within crop [m] of the matched scan; min_score, max_std [m]: a loop edge's
    acceptance; chain_sigma, loop_sigma, filter_sigma: (σ_xy [m], σ_θ [rad]) of each kind of
    edge; confirm_gate, filter_gate: (m, rad) of agreement (module docstring); cauchy: c of ρ,
    in σ; iterations: Gauss–Newton's, at most."""

    chain: MatcherParams = MatcherParams(linear_window=0.3, angular_window=0.2, angular_step=0.01,
                                         fine_steps=3, sigma=0.1, max_distance=0.4, prior_xy=0.05,
                                         prior_xy_per_m=0.05, prior_theta=0.08, prior_theta_per_rad=0.05)
    chain_scans: int = 8
    same_guess: tuple[float, float] = (0.1, 0.05)
    loop: MatcherParams = MatcherParams(linear_window=0.6, angular_window=0.3, angular_step=0.01,
                                        fine_steps=3, sigma=0.1, max_distance=0.4, motion_prior=False)
    loop_radius: float = 4.0
    loop_gap: int = 30
    loop_every: int = 3
    loop_scans: int = 6
    meters_per_cell: float = 0.1
    crop: float = 10.0
    min_score: float = -0.4
    max_std: float = 0.03
    chain_sigma: tuple[float, float] = (0.05, 0.02)
    loop_sigma: tuple[float, float] = (0.1, 0.04)
    filter_sigma: tuple[float, float] = (0.05, 0.02)
    confirm_gate: tuple[float, float] = (0.1, 0.05)
    filter_gate: tuple[float, float] = (0.2, 0.1)
    cauchy: float = 3.0
    iterations: int = 15


@dataclass
class Edges:
    """(E,) from-node i and to-node j; z (E, 3): the pose of j in i's frame; sigma (E, 3) its σ."""

    i: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    j: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    z: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    sigma: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @classmethod
    def between(cls, i, j, z, sigma: tuple[float, float]) -> "Edges":
        """Edges of one (σ_xy, σ_θ)."""
        i, j = np.asarray(i, dtype=int), np.asarray(j, dtype=int)
        return cls(i, j, np.asarray(z, dtype=float).reshape(-1, 3),
                   np.tile([sigma[0], sigma[0], sigma[1]], (i.size, 1)))

    @classmethod
    def steps(cls, poses: np.ndarray, sigma: tuple[float, float]) -> "Edges":
        """The edges (k − 1, k) of the steps between consecutive `poses` (K, 3)."""
        ids = np.arange(1, poses.shape[0])
        return cls.between(ids - 1, ids, relative_poses(poses[1:], poses[:-1]), sigma)

    def __add__(self, other: "Edges") -> "Edges":
        return Edges(*(np.concatenate((getattr(self, f), getattr(other, f)))
                       for f in ("i", "j", "z", "sigma")))

    def where(self, keep: np.ndarray) -> "Edges":
        return Edges(self.i[keep], self.j[keep], self.z[keep], self.sigma[keep])

    def __len__(self) -> int:
        return int(self.i.size)


def edge_errors(poses: np.ndarray, edges: Edges) -> np.ndarray:
    """(E, 3) e_ij of eq. 1 at `poses` (K, 3)."""
    local = relative_poses(poses[edges.j], poses[edges.i])
    cz, sz = np.cos(edges.z[:, 2]), np.sin(edges.z[:, 2])
    ex, ey = local[:, 0] - edges.z[:, 0], local[:, 1] - edges.z[:, 1]
    return np.column_stack((cz * ex + sz * ey, -sz * ex + cz * ey, wrap_angle(local[:, 2] - edges.z[:, 2])))


def _within(errors: np.ndarray, gate: tuple[float, float]) -> np.ndarray:
    """(E,) whether each error (E, 3) lies within the gate (m, rad)."""
    return (np.hypot(errors[:, 0], errors[:, 1]) < gate[0]) & (np.abs(errors[:, 2]) < gate[1])


def optimize(poses: np.ndarray, edges: Edges, params: GraphParams = GraphParams(),
             robust: bool = True) -> np.ndarray:
    """(K, 3) the poses of least cost (module docstring; `robust`: Cauchy's ρ, else least
    squares), from `poses` (K, 3)."""
    poses = np.array(poses, dtype=float)
    k, e = poses.shape[0], len(edges)
    if e == 0:
        return poses
    cols = np.concatenate((3 * edges.i[:, None] + np.arange(3), 3 * edges.j[:, None] + np.arange(3)), axis=1)
    rows = np.broadcast_to(np.arange(3 * e).reshape(e, 3, 1), (e, 3, 6)).reshape(-1)
    cols = np.broadcast_to(cols[:, None, :], (e, 3, 6)).reshape(-1)
    gauge = sparse.diags(np.r_[np.full(3, 1e9), np.full(3 * k - 3, 1e-9)])
    for _ in range(params.iterations):
        white = edge_errors(poses, edges) / edges.sigma
        root_w = np.ones(e)
        if robust:
            root_w = np.sqrt(1.0 / (1.0 + (white ** 2).sum(axis=1) / params.cauchy ** 2))
        # ∂e/∂(t_i, θ_i, t_j, θ_j); R_z^T R_i^T is the rotation by −(θ_i + θ_z)
        pi, pj = poses[edges.i], poses[edges.j]
        dx, dy = pj[:, 0] - pi[:, 0], pj[:, 1] - pi[:, 1]
        c, s = np.cos(pi[:, 2] + edges.z[:, 2]), np.sin(pi[:, 2] + edges.z[:, 2])
        jac = np.zeros((e, 3, 6))
        jac[:, 0, 3], jac[:, 0, 4], jac[:, 1, 3], jac[:, 1, 4] = c, s, -s, c
        jac[:, :2, 0:2] = -jac[:, :2, 3:5]
        jac[:, 0, 2], jac[:, 1, 2] = -s * dx + c * dy, -c * dx - s * dy
        jac[:, 2, 2], jac[:, 2, 5] = -1.0, 1.0
        jac *= (root_w[:, None] / edges.sigma)[:, :, None]
        a = sparse.csr_matrix((jac.reshape(-1), (rows, cols)), shape=(3 * e, 3 * k))
        step = spsolve((a.T @ a + gauge).tocsc(), -(a.T @ (white * root_w[:, None]).reshape(-1)))
        poses += step.reshape(k, 3)
        poses[:, 2] = wrap_angle(poses[:, 2])
        if np.abs(step).max() < 1e-5:
            break
    return poses


def scans_table(poses: np.ndarray, scans: list[np.ndarray], nodes, centre, params: GraphParams,
                matcher: MatcherParams) -> ScoreField:
    """The `matcher`'s table of the endpoints of the `nodes`' scans drawn at their `poses` (those
    within crop of `centre`), each endpoint one occupied cell of meters_per_cell."""
    points = []
    for n in nodes:
        c, s = np.cos(poses[n, 2]), np.sin(poses[n, 2])
        p = scans[n]
        points.append(np.column_stack((poses[n, 0] + c * p[:, 0] - s * p[:, 1],
                                       poses[n, 1] + s * p[:, 0] + c * p[:, 1])))
    centre = np.asarray(centre[:2], dtype=float)
    points = np.concatenate(points).reshape(-1, 2)
    points = points[np.abs(points - centre).max(axis=1) < params.crop]
    margin = matcher.linear_window + matcher.max_distance + 1.0
    low = (points.min(axis=0) if len(points) else centre) - margin
    high = (points.max(axis=0) if len(points) else centre) + margin
    grid = OccupancyGrid.empty(high[0] - low[0], high[1] - low[1], params.meters_per_cell, origin=tuple(low))
    cx, cy = grid.world_to_cell(points[:, 0], points[:, 1])
    inside = grid.contains(cx, cy)
    grid.cells[cy[inside], cx[inside]] = 100
    return likelihood_table(grid, matcher.sigma, matcher.max_distance, thick=False)


def chain_poses(odometry: np.ndarray, estimates: np.ndarray, scans: list[np.ndarray],
                params: GraphParams = GraphParams()) -> np.ndarray:
    """(K, 3) F: F_0 the first estimate; F_k scan k matched against the last chain_scans scans at
    F, from F_{k−1} moved by the filter's step (`estimates`) and, unless the two guesses lie
    within same_guess, by the odometry's, each under its motion prior (`prior_std`), the match of
    the higher posterior kept (a max-mixture)."""
    filter_steps = relative_poses(estimates[1:], estimates[:-1])
    odometry_steps = relative_poses(odometry[1:], odometry[:-1])
    apart = odometry_steps - filter_steps
    apart[:, 2] = wrap_angle(apart[:, 2])
    same = _within(apart, params.same_guess)  # the odometry's guess is the filter's, near enough
    chained = np.zeros((len(scans), 3))
    chained[0] = estimates[0]
    for k in range(1, len(scans)):
        steps = filter_steps[k - 1:k] if same[k - 1] else (filter_steps[k - 1], odometry_steps[k - 1])
        table, best = None, None
        for step in steps:
            guess = Pose2D.from_array(chained[k - 1]).compose(Pose2D.from_array(step)).as_array()
            if table is None:
                table = scans_table(chained, scans, range(max(0, k - params.chain_scans), k), guess, params,
                                    params.chain)
            match = match_scan(table, scans[k], guess, params.chain, prior_std(params.chain, step))
            # the better posterior; a match beats no match (whose posterior is NaN)
            if best is None or (match.matched and not match.posterior <= best.posterior):
                best = match
        chained[k] = best.pose
    return chained


def find_loops(poses: np.ndarray, scans: list[np.ndarray], params: GraphParams = GraphParams()) -> Edges:
    """The loop matches (j, k) of the module docstring at `poses` (K, 3), agreeing or not."""
    found: list[tuple[int, int, np.ndarray]] = []
    for k in range(params.loop_gap, poses.shape[0], params.loop_every):
        old = poses[: k - params.loop_gap + 1, :2]
        near = np.flatnonzero(np.hypot(*(old - poses[k, :2]).T) < params.loop_radius)
        # one old node per pass through the place: the nearest of each run of nearby nodes
        for run in np.split(near, np.flatnonzero(np.diff(near) > params.loop_scans) + 1) if near.size else ():
            j = int(run[np.argmin(np.hypot(*(poses[run, :2] - poses[k, :2]).T))])
            nodes = range(max(0, j - params.loop_scans),
                          min(k - params.loop_gap + 1, j + params.loop_scans + 1))
            table = scans_table(poses, scans, nodes, poses[k], params, params.loop)
            match = match_scan(table, scans[k], poses[k], params.loop)
            sharp = np.sqrt(max(match.covariance[0, 0], match.covariance[1, 1])) <= params.max_std
            if match.matched and match.score >= params.min_score and sharp:
                found.append((j, k, relative_poses(match.pose, poses[j])[0]))
    if not found:
        return Edges()
    j, k, z = zip(*found)
    return Edges.between(j, k, np.array(z), params.loop_sigma)


def confirmations(loops: Edges, estimates: np.ndarray, params: GraphParams = GraphParams()) -> Edges:
    """The loop edges that agree with the filter's `estimates` (within confirm_gate), each
    measuring the filter's own relative pose (module docstring)."""
    loops = loops.where(_within(edge_errors(estimates, loops), params.confirm_gate))
    return Edges(loops.i, loops.j, relative_poses(estimates[loops.j], estimates[loops.i]), loops.sigma)


@dataclass(frozen=True)
class ClosedGraph:
    """poses (K, 3) of the closed graph; chained (K, 3): F; loops: its loop edges (the
    confirmations); disagreeing_loops: the matches left out; replaced_steps: the filter steps
    the chain stood in for."""

    poses: np.ndarray
    chained: np.ndarray
    loops: Edges
    disagreeing_loops: int
    replaced_steps: int

    def as_dict(self) -> dict:
        return {"loops": len(self.loops), "loops_left_out": self.disagreeing_loops,
                "replaced_steps": self.replaced_steps}


def close_loops(estimates: np.ndarray, odometry: np.ndarray, scans: list[np.ndarray],
                params: GraphParams = GraphParams()) -> ClosedGraph:
    """The graph of the module docstring over K key frames: the filter's `estimates` (K, 3), the
    `odometry` (K, 3) at the same scans and their `scans` (K × (M_k, 2) endpoints in the robot
    frame)."""
    estimates = np.asarray(estimates, dtype=float).reshape(-1, 3)
    if estimates.shape[0] < 2:
        return ClosedGraph(estimates.copy(), estimates.copy(), Edges(), 0, 0)
    chained = chain_poses(np.asarray(odometry, dtype=float).reshape(-1, 3), estimates, scans, params)
    chain = Edges.steps(chained, params.chain_sigma)
    found = find_loops(estimates, scans, params)
    loops = confirmations(found, estimates, params)
    poses = optimize(estimates, chain + loops, params)
    steps = Edges.steps(estimates, params.filter_sigma)
    agree = _within(edge_errors(poses, steps), params.filter_gate)
    poses = optimize(poses, chain.where(~agree) + loops + steps.where(agree), params, robust=False)
    return ClosedGraph(poses, chained, loops, len(found) - len(loops), int((~agree).sum()))
