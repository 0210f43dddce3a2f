"""DIR/report.md and its figures from the results of `mbot_lab.report.measure`.

The figures go beside the report as NAME.png and NAME.svg; report.md links the PNGs. A figure
whose experiment did not run (the exploration under --quick) is one line saying so.
"""

from __future__ import annotations

from pathlib import Path

from mbot_lab.report import tables

__all__ = ["FIGURES", "write_report"]

FIGURES = (
    ("step_responses", "Wheel-speed step responses", "steps"),
    ("calibration", "Calibration fits", "sweep"),
    ("drive_square", "Drive square: odometry, SLAM and truth", "square"),
    ("slam_trajectory", "SLAM trajectory on the course log", "slam"),
    ("slam_map", "SLAM map", "slam"),
    ("particles", "Particle cloud", "timing"),
    ("astar_paths", "A* paths on the test grids", "planning"),
    ("explored_map", "Explored small-dungeon map", "exploration"),
)
"""(file name, caption, the result it is drawn from)."""


def _draw(name: str, result):
    from mbot_lab.report import figures

    draw = {"step_responses": figures.step_responses, "calibration": figures.calibration_fits,
            "drive_square": figures.drive_square, "slam_trajectory": figures.slam_trajectory,
            "slam_map": figures.slam_map, "particles": figures.particle_cloud,
            "astar_paths": figures.astar_paths, "explored_map": figures.explored_map}[name]
    return draw(result)


def write_report(results: dict, out: Path, title: str = "BotLab report") -> Path:
    """Write out/report.md and the figures; returns the report's path."""
    from mbot_lab.report import figures

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    student = sorted(n for n, who in results["components"].items() if who == "student")
    lines = [f"# {title}", "",
             "Components: " + (f"the student's {', '.join(student)}; the reference for the rest."
                               if student else "the reference for every component."),
             "Run time: " + ", ".join(f"{k} {v:.1f} s" for k, v in results["seconds"].items()) + ".",
             "", "## Tables", "", tables.markdown(results), "## Figures", ""]
    for name, caption, source in FIGURES:
        if results.get(source) is None:
            lines += [f"- {caption}: not run (the exploration is skipped under --quick).", ""]
            continue
        figures.save(_draw(name, results[source]), out, name)
        lines += [f"### {caption}", "", f"![{caption}]({name}.png) ([SVG]({name}.svg))", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
