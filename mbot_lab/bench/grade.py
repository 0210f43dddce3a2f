"""Grading benchmark: the wall time of grading the reference, completely and per stage, and of a
batch graded in parallel.

``mbot-lab bench grade [--stages S,…] [--batch N] [--jobs J] [--json]`` makes a submission of the
reference (`grader.submission.reference_submission`), grades it with every check, hidden ones
included, and prints JSON with:

- ``one``: the whole grade's wall time, score and max score, and per stage its wall time and score;
- ``batch``: N copies of the reference graded into a folder with J jobs (each an ``mbot-lab
  grade`` process), the batch's wall time, the time per submission and whether every copy scored
  what the single grade did.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from mbot_lab.commands._options import number, print_json

NAME = "grade"
HELP = "wall time to grade the reference, per stage, and a batch"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--stages", metavar="S,…", help="grade only these stages (default: all)")
    parser.add_argument("--rubric", metavar="FILE", help="rubric file (default grader/rubric.toml)")
    parser.add_argument("--batch", type=number(int, min=0), default=10, metavar="N",
                        help="copies of the reference in the batch (default 10; 0: no batch)")
    parser.add_argument("--jobs", type=number(int, min=1), default=2, metavar="J",
                        help="batch jobs (default 2)")
    parser.add_argument("--json", action="store_true", help="JSON output (the default; kept for symmetry)")


def run(args: argparse.Namespace) -> int:
    from grader.batch import grade_batch, subprocess_grader
    from grader.core import grade_submission
    from grader.rubric import load_rubric
    from grader.submission import locate, reference_submission
    from mbot_lab.commands.grade import grade_options, in_process_grader, parse_stages

    rubric = load_rubric(args.rubric)
    stages = parse_stages(args.stages, rubric.stages)
    with tempfile.TemporaryDirectory(prefix="mbot-lab-bench-grade-") as tmp:
        reference = reference_submission(Path(tmp) / "reference")
        start = time.perf_counter()
        result = grade_submission(reference, rubric=rubric, stages=stages)
        one = {"wall_s": round(time.perf_counter() - start, 2), "score": result["score"],
               "max_score": result["max_score"], "error": result["error"],
               "isolation": result["isolation"],
               "stages": {name: {"wall_s": round(stage["wall_s"], 2), "score": stage["score"],
                                 "max_score": stage["max_score"]}
                          for name, stage in result["stages"].items()}}
        out = {"one": one}
        if args.batch > 0:
            folder = Path(tmp) / "class"
            for i in range(args.batch):
                shutil.copytree(reference, folder / f"reference-{i:02d}")
            grade_one = subprocess_grader(grade_options(rubric, stages, None)) if args.jobs > 1 else \
                in_process_grader(rubric, stages, None)
            start = time.perf_counter()
            results = grade_batch(locate([folder], scratch=Path(tmp) / "scratch"),
                                  Path(tmp) / "grades", jobs=args.jobs, grade_one=grade_one)
            wall = time.perf_counter() - start
            out["batch"] = {"submissions": args.batch, "jobs": args.jobs, "wall_s": round(wall, 2),
                            "per_submission_s": round(wall / args.batch, 2),
                            "graded": sum(r["error"] is None for r in results.values()),
                            "same_score": all(r["score"] == result["score"]
                                              for r in results.values())}
    print_json(out)
    return 0
