"""The grading stages, one per component; each module registers its checks (`grader.checks.check`).

Importing this package registers every check.
"""

from grader.stages import control, odometry, planning, slam  # noqa: F401
