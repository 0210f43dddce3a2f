"""Where the project's bundled data lives (worlds, maps, planning grids, the real course logs),
and the folders a command writes into (`output_folder`)."""

from pathlib import Path

from mbot_lab.errors import MbotLabError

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


def output_folder(path: str | Path, what: str = "--out") -> Path:
    """`path` as a folder to write into, made if needed; a path that cannot be one is a sentence
    naming `what` (the option or argument that gave it), before any work is done."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise MbotLabError(f"{what} {path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MbotLabError(f"{what} {path}: cannot be made a folder ({exc.strerror})") from None
    return path
