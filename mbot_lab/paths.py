"""Where the project's bundled data lives (worlds, maps, planning grids, the real course logs)."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
WORLDS = REPO / "worlds"
MAPS = WORLDS / "maps"
ASTAR = WORLDS / "astar"
MOVINGAI = WORLDS / "movingai"
TEST_DATA = REPO / "tests" / "data"
LOGS = TEST_DATA / "logs"

#: The W18 staff log in which the robot drives a 1 m square (LIDAR, encoders, IMU, SLAM_POSE, TRUE_POSE).
DRIVE_SQUARE_LOG = LOGS / "sweep_drive_square_10mx10m_5cm.log"
#: The W18 staff log in which the robot stands still in the convex arena.
CONVEX_LOG = LOGS / "sweep_convex_10mx10m_5cm.log"
#: The classic 2-D lidar SLAM datasets (Radish / Freiburg "corrected" CARMEN logs), by name.
CARMEN = TEST_DATA / "carmen"
DATASETS = {"intel": CARMEN / "intel-corrected.log.gz",
            "freiburg-101": CARMEN / "freiburg-101-corrected.log.gz"}
