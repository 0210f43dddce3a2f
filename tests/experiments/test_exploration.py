"""The whole stack explores small-dungeon on the simulator with the particle filter's pose and
comes home — the course's rule (≥ 95 % mapped, back within 0.05 m). One seeded run (≈ 35 s);
more seeds and large-dungeon are in `mbot-lab bench exploration`."""

import pytest

from mbot_lab.experiments.exploration import run_exploration


@pytest.mark.reference
def test_small_dungeon_is_explored_and_the_robot_returns_home():
    result = run_exploration("small-dungeon", seed=0, time_limit_s=1500.0)
    assert result["state"] == "completed", result["reason"]
    assert result["explored_fraction"] >= 0.95
    assert result["return_error_m"] <= 0.05
    assert result["slam_pose_error_m"] <= 0.03
