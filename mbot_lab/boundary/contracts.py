"""What every student function must return: shapes, dtypes, finiteness and ranges.

Each component function (``"slam.action_model"``, ``"sample_action"``) or method
(``"planning.astar"``, ``"Planner.plan"``) may declare a check of its return value against its
arguments. A value that breaks it is the student's error, reported with the student's function,
file and line ("… returned an array of shape (1000, 2); it must be (1000, 3), the shape of
particles") instead of an IndexError deep inside the reference code that consumes it.

The checks state the contract of the stubs' docstrings; they do not judge whether a value is
*right* (that is the grader's), only whether it can be used at all.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

__all__ = ["ContractViolation", "check_result", "CONTRACTS"]

Check = Callable[[Any, dict], None]


class ContractViolation(Exception):
    """The value a student function returned breaks its contract; the message says how."""


def _shape(value) -> str:
    return "(" + ", ".join(str(n) for n in np.shape(value)) + (",)" if np.ndim(value) == 1 else ")")


def _array(value, what: str, *, dtype: str = "float", ndim: int | None = None,
           finite: bool = True) -> np.ndarray:
    if not isinstance(value, np.ndarray):
        raise ContractViolation(f"returned {_kind(value)}; {what} must be a numpy array")
    if dtype == "float" and not np.issubdtype(value.dtype, np.floating):
        raise ContractViolation(f"returned an array of dtype {value.dtype}; {what} must be floats")
    if dtype == "int" and not np.issubdtype(value.dtype, np.integer):
        raise ContractViolation(f"returned an array of dtype {value.dtype}; {what} must be integers")
    if dtype == "bool" and value.dtype != np.bool_:
        raise ContractViolation(f"returned an array of dtype {value.dtype}; {what} must be bool")
    if ndim is not None and value.ndim != ndim:
        raise ContractViolation(f"returned an array of shape {_shape(value)}; {what} must have "
                                f"{ndim} dimension{'s' if ndim != 1 else ''}")
    if finite and dtype == "float" and not np.all(np.isfinite(value)):
        bad = int(np.count_nonzero(~np.isfinite(value)))
        raise ContractViolation(f"returned {what} with {bad} NaN or infinite value"
                                f"{'s' if bad != 1 else ''}")
    return value


def _kind(value) -> str:
    if value is None:
        return "None"
    if isinstance(value, np.ndarray):
        return f"an array of shape {_shape(value)}"
    return f"a {type(value).__name__}"


def _number(value, what: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        if isinstance(value, np.ndarray) and value.size == 1:
            value = value.item()
        else:
            raise ContractViolation(f"returned {_kind(value)}; {what} must be a number")
    if not math.isfinite(float(value)):
        raise ContractViolation(f"returned {float(value)} for {what}; it must be finite")
    return float(value)


def _is(value, cls: type) -> bool:
    """isinstance, or a student's copy of the same interface dataclass (a submission made from
    the reference defines its own; it crosses the boundary as the reference's)."""
    import dataclasses

    return isinstance(value, cls) or (type(value).__name__ == cls.__name__
                                      and dataclasses.is_dataclass(value))


def _wrapped(theta, what: str) -> None:
    theta = np.asarray(theta, dtype=float)
    if np.any(theta <= -math.pi - 1e-9) or np.any(theta > math.pi + 1e-9):
        worst = float(theta.flat[int(np.argmax(np.abs(theta)))])
        raise ContractViolation(f"returned {what} {worst:.4f} rad; angles must be wrapped to (−π, π] "
                                "(mbot_lab.geometry.wrap_angle)")


# -- building blocks -------------------------------------------------------------------------------

def numbers(count: int, what: str = "the values") -> Check:
    def check(value, args):
        if not isinstance(value, (tuple, list)) or len(value) != count:
            raise ContractViolation(f"returned {_kind(value)}; {what} must be a tuple of {count} numbers")
        for v in value:
            _number(v, what)
    return check


def number(what: str = "the value") -> Check:
    return lambda value, args: _number(value, what)


def boolean(value, args) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise ContractViolation(f"returned {_kind(value)}; it must be True or False")


def like(argument: str, what: str | None = None, wrapped_column: int | None = None) -> Check:
    """A float array of the same shape as `argument`, finite (θ column wrapped when given)."""
    def check(value, args):
        name = what or f"the new {argument}"
        reference = np.asarray(args[argument])
        array = _array(value, name)
        if array.shape != reference.shape:
            raise ContractViolation(f"returned an array of shape {_shape(array)}; {name} must be "
                                    f"{_shape(reference)}, the shape of {argument}")
        if wrapped_column is not None:
            _wrapped(array[..., wrapped_column], "θ")
    return check


def pose3(value, args) -> None:
    array = np.asarray(value) if isinstance(value, (tuple, list)) else value
    array = _array(array, "the pose")
    if array.shape != (3,):
        raise ContractViolation(f"returned an array of shape {_shape(array)}; the pose must be (3,) "
                                "[x, y, θ]")
    _wrapped(array[2], "θ")


def pose2d(value, args) -> None:
    from mbot_lab.geometry import Pose2D

    if not _is(value, Pose2D):
        raise ContractViolation(f"returned {_kind(value)}; it must be a Pose2D")
    for name in ("x", "y", "theta"):
        _number(getattr(value, name), f"the pose's {name}")
    _wrapped(value.theta, "θ")


def poses(value, args, what: str = "the path") -> None:
    array = _array(value, what, ndim=2)
    if array.shape[1] != 3:
        raise ContractViolation(f"returned an array of shape {_shape(array)}; {what} must be (N, 3) "
                                "[x, y, θ]")


def log_weights(value, args) -> None:
    array = _array(value, "the log-likelihoods", ndim=1, finite=False)
    n = np.shape(args["particles"])[0]
    if array.shape != (n,):
        raise ContractViolation(f"returned an array of shape {_shape(array)}; the log-likelihoods "
                                f"must be ({n},), one per particle")
    if np.any(np.isnan(array)) or np.any(array == np.inf):
        raise ContractViolation("returned NaN or +∞ log-likelihoods; each must be a number or −∞")


def indices(value, args) -> None:
    n = int(np.shape(args["weights"])[0])
    count = args.get("count")
    expected = n if count is None else int(count)
    array = _array(value, "the indices", dtype="int", ndim=1)
    if array.shape != (expected,):
        raise ContractViolation(f"returned {array.shape[0]} indices; there must be {expected}")
    if array.size and (array.min() < 0 or array.max() >= n):
        raise ContractViolation(f"returned index {int(array.max() if array.max() >= n else array.min())}; "
                                f"indices must lie in [0, {n})")


def normalized(value, args) -> None:
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ContractViolation(f"returned {_kind(value)}; it must be a tuple (weights, ok)")
    weights, ok = value
    n = np.shape(args["log_weights"])[0]
    weights = _array(weights, "the weights", ndim=1)
    if weights.shape != (n,):
        raise ContractViolation(f"returned weights of shape {_shape(weights)}; there must be ({n},)")
    if np.any(weights < 0) or abs(float(weights.sum()) - 1.0) > 1e-6:
        raise ContractViolation("returned weights that are negative or do not sum to 1")
    boolean(ok, args)


def particles(count_arg: str) -> Check:
    def check(value, args):
        n = int(args[count_arg])
        array = _array(value, "the particles", ndim=2)
        if array.shape != (n, 3):
            raise ContractViolation(f"returned an array of shape {_shape(array)}; the particles must be "
                                    f"({n}, 3)")
    return check


def grid_like(dtype: str, what: str, nonnegative: bool = False, source: str = "grid") -> Check:
    def check(value, args):
        reference = args[source]
        shape = reference.cells.shape if hasattr(reference, "cells") else np.shape(reference)
        array = _array(value, what, dtype=dtype, finite=False)
        if array.shape != shape:
            raise ContractViolation(f"returned an array of shape {_shape(array)}; {what} must be "
                                    f"{_shape(np.empty(shape))}, the grid's (rows, cols)")
        if dtype == "float" and np.any(np.isnan(array)):
            raise ContractViolation(f"returned NaN in {what}")
        if nonnegative and np.any(array < 0):
            raise ContractViolation(f"returned negative values in {what}")
    return check


def plan_result(value, args) -> None:
    from mbot_lab.planning.astar import PlanResult

    if not _is(value, PlanResult):
        raise ContractViolation(f"returned {_kind(value)}; it must be a PlanResult")
    if value.ok:
        poses(value.poses, args, "PlanResult.poses")
        if len(value.poses) < 1:
            raise ContractViolation("returned an ok PlanResult without poses")


def optional_cells(value, args) -> None:
    if value is None:
        return
    if not isinstance(value, (list, tuple)) or not all(
            isinstance(c, (list, tuple)) and len(c) == 2 for c in value):
        raise ContractViolation(f"returned {_kind(value)}; it must be a list of (row, col) or None")


def optional_path(value, args) -> None:
    if value is not None:
        poses(value, args)


def instance_of(type_path: str) -> Check:
    module, name = type_path.rsplit(".", 1)

    def check(value, args):
        import importlib

        cls = getattr(importlib.import_module(module), name)
        if not _is(value, cls):
            raise ContractViolation(f"returned {_kind(value)}; it must be a {name}")
    return check


def nothing(value, args) -> None:
    if value is not None:
        raise ContractViolation(f"returned {_kind(value)}; it must change its argument in place and "
                                "return None")


def finite_fields(type_path: str) -> Check:
    is_type = instance_of(type_path)

    def check(value, args):
        import dataclasses

        is_type(value, args)
        for f in dataclasses.fields(value):
            v = getattr(value, f.name)
            if isinstance(v, float):
                _number(v, f"{type(value).__name__}.{f.name}")
    return check


def list_of(type_path: str) -> Check:
    is_type = instance_of(type_path)

    def check(value, args):
        if not isinstance(value, list):
            raise ContractViolation(f"returned {_kind(value)}; it must be a list")
        for item in value:
            is_type(item, args)
    return check


CONTRACTS: dict[str, dict[str, Check]] = {
    "control.pid": {"PID.update": number("the output")},
    "control.calibration": {"fit_line": finite_fields("mbot_lab.control.calibration.LinearFit"),
                            "fit_calibration": instance_of("mbot_lab.control.calibration.Calibration")},
    "control.wheel_speed": {"WheelSpeedController.update": numbers(2, "the duties")},
    "control.body_frame": {"BodyFrameController.update": numbers(2, "the wheel speeds")},
    "control.motion": {"MotionController.update": numbers(2, "(v, ω)")},
    "odometry.odometry": {"odometry_step": like("pose", "the new pose", wrapped_column=2),
                          "Odometry.update": pose2d},
    "odometry.gyrodometry": {"fuse_heading": number("Δθ"),
                             "gyrodometry_step": like("pose", "the new pose", wrapped_column=2),
                             "Gyrodometry.update": pose2d},
    "slam.mapping": {"moving_scan": instance_of("mbot_lab.slam.moving_scan.MovingScan"),
                     "update_map": nothing},
    "slam.action_model": {"motion_deltas": numbers(3, "(α, Δs, Δθ − α)"),
                          "robot_moved": boolean,
                          "sample_action": like("particles", wrapped_column=2)},
    "slam.sensor_model": {"log_likelihood": log_weights},
    "slam.resampling": {"low_variance_indices": indices,
                        "low_variance_resample": like("particles")},
    "slam.particle_filter": {"normalize_log_weights": normalized, "estimate_pose": pose3,
                             "uniform_free_particles": particles("n"),
                             "ParticleFilter.update": pose3},
    "planning.obstacle_distance": {
        "obstacle_distances": grid_like("float", "the distances", nonnegative=True),
        "distance_transform": grid_like("float", "the distances", nonnegative=True,
                                        source="obstacles")},
    "planning.astar": {"plan": plan_result, "Planner.plan": plan_result,
                       "plan_cells": optional_cells, "Planner.cost_of": number("the cost")},
    "planning.pruning": {"prune_path": lambda v, a: poses(v, a, "the pruned path"),
                         "segment_is_clear": boolean},
    "planning.frontiers": {"frontier_mask": grid_like("bool", "the frontier mask"),
                           "find_frontiers": list_of("mbot_lab.planning.frontiers.Frontier")},
    "planning.exploration": {"Explorer.update": optional_path},
}


def check_result(component: str, qualname: str, arguments: dict, value: Any) -> None:
    """Raise ContractViolation when `value` breaks the contract of component.qualname."""
    check = CONTRACTS.get(component, {}).get(qualname)
    if check is not None:
        check(value, arguments)
