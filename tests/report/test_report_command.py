"""`mbot-lab report`: a --quick run on the reference writes report.md with the seven tables and
its figures; without matplotlib it says how to install it; nothing else needs matplotlib."""

import re
import subprocess
import sys

import pytest

from mbot_lab.cli import main


def test_report_without_matplotlib_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib raises ImportError
    assert main(["report", "--quick", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'mbot-lab[report]'" in err
    assert not (tmp_path / "r").exists()


def test_the_commands_do_not_need_matplotlib():
    code = ("import sys, mbot_lab.cli as cli; cli.build_parser(); "
            "assert not any(m.split('.')[0] == 'matplotlib' for m in sys.modules), 'imported'")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True).returncode == 0


def test_report_out_must_be_a_folder(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    target = tmp_path / "file"
    target.write_text("")
    assert main(["report", "--quick", "--out", str(target)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    pytest.importorskip("matplotlib")
    out = tmp_path_factory.mktemp("report")
    status = main(["report", "--quick", "--out", str(out)])
    return status, out


@pytest.mark.reference
def test_quick_report_on_the_reference_writes_the_seven_tables(quick_report, capsys):
    status, out = quick_report
    assert status == 0
    text = (out / "report.md").read_text()
    titles = re.findall(r"^\*\*Table (\w+)\.", text, flags=re.M)
    assert titles == ["I", "II", "III", "IV", "V", "VI", "VII"]
    assert "the reference for every component" in text
    # measured numbers: Table IV's four particle counts, Table V's two rows, no empty RMSE
    table4 = text.split("**Table IV.")[1].split("**Table V.")[0]
    assert [row.split("|")[1].strip() for row in table4.splitlines() if re.match(r"\| \d", row)] == [
        "100", "300", "500", "1000"]
    table5 = text.split("**Table V.")[1].split("**Table VI.")[0]
    assert re.search(r"\| raw \| 0\.\d{4} \| 0\.\d{4} \| 0\.\d{4} \|", table5)
    assert re.search(r"\| aligned \| 0\.\d{4} \| 0\.\d{4} \| 0\.\d{4} \|", table5)
    assert "| maze |" in text.split("**Table VI.")[1]


@pytest.mark.reference
def test_quick_report_writes_each_figure_as_png_and_svg_and_links_it(quick_report):
    status, out = quick_report
    text = (out / "report.md").read_text()
    for name in ("step_responses", "calibration", "drive_square", "slam_trajectory", "slam_map",
                 "particles", "astar_paths"):
        assert (out / f"{name}.png").stat().st_size > 1000 and (out / f"{name}.svg").exists()
        assert f"({name}.png)" in text
    assert not (out / "explored_map.png").exists()
    assert "Explored small-dungeon map: not run" in text


@pytest.mark.reference
def test_quick_report_on_a_submission_names_the_students_components(tmp_path):
    """The reference's A* copied into a submission, run behind the student boundary: the report
    says whose code ran and still has its seven tables."""
    pytest.importorskip("matplotlib")
    from pathlib import Path

    from mbot_lab.components import reference_module

    root = tmp_path / "submission"
    (root / "planning").mkdir(parents=True)
    (root / "planning" / "astar.py").write_text(Path(reference_module("planning.astar").__file__).read_text())
    result = subprocess.run(
        [sys.executable, "-m", "mbot_lab.cli", "report", "--quick", "--student", "planning.astar",
         "--submission", str(root), "--out", str(tmp_path / "r")],
        capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "student planning.astar" in result.stdout
    text = (tmp_path / "r" / "report.md").read_text()
    assert "the student's planning.astar; the reference for the rest" in text
    assert len(re.findall(r"^\*\*Table \w+\.", text, flags=re.M)) == 7
    assert (tmp_path / "r" / "astar_paths.png").exists()
