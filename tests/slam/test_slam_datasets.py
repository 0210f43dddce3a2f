"""Full SLAM beyond the course arena: the start of the Freiburg 101 dataset, imported and replayed
with no flags (the log's preset and its tuning: scan-matching proposal, a map that grows).

The whole datasets run in `mbot-lab bench slam-datasets` (minutes); here the first 80 key frames
(~40 m of travel, a corridor and a turn), where dead reckoning is already off by decimetres.
"""

import json
import math

import pytest

from mbot_lab.cli import main
from mbot_lab.config import preset
from mbot_lab.logs.carmen import read_carmen, write_lcm
from mbot_lab.paths import DATASETS
from mbot_lab.nodes.slam_node import SlamConfig, tuned_config
from mbot_lab.slam.scan_matcher import MatcherParams

SCANS = 80


@pytest.fixture(scope="module")
def freiburg_start(tmp_path_factory):
    log = read_carmen(DATASETS["freiburg-101"]).first(SCANS)
    path = tmp_path_factory.mktemp("carmen") / "fr101-start.log"
    write_lcm(log, path, origin="carmen:freiburg-101 (first 80 scans)")
    return path


@pytest.mark.reference
def test_replay_with_no_flags_holds_the_building(freiburg_start, tmp_path, capsys):
    tum = tmp_path / "fr.tum"
    assert main(["replay", str(freiburg_start), "--json", "--particles", "300",
                 "--export", "tum", str(tum)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["preset"] == "radish-sick" and result["scans"] == SCANS
    slam = result["rmse"]["aligned"]["position"]
    odometry = result["odometry_rmse"]["aligned"]["position"]
    assert slam < 0.12 and odometry > 3 * slam
    (one_metre, *_) = result["relative_error"]
    assert one_metre["distance"] == 1.0 and one_metre["translation_rmse"] < 0.08
    lines = tum.read_text().splitlines()
    assert len(lines) == SCANS and len(lines[0].split()) == 8
    assert (tmp_path / "fr.truth.tum").read_text().count("\n") == SCANS
    # the filter's N_eff beside the one of the filter that made the log (its NEFF lines)
    header, *rows = (tmp_path / "fr.neff.csv").read_text().splitlines()
    assert header == "utime,effective_size,log_effective_size" and len(rows) == SCANS
    assert all(float(row.split(",")[2]) > 0 for row in rows)
    assert 1 <= result["effective_size"]["min"] <= result["effective_size"]["mean"] <= 300
    assert result["log_effective_size"]["mean"] > 0
    # the building preset closes a pose graph at the end: the score is of its trajectory, and
    # the filter's own estimates are scored beside it
    assert result["graph"]["loops"] >= 1 and result["graph"]["replaced_steps"] >= 0
    assert result["online_rmse"]["aligned"]["position"] < 0.12


def test_an_unknown_export_format_is_one_sentence_before_the_run(freiburg_start, capsys):
    assert main(["replay", str(freiburg_start), "--export", "kitti", "x.txt"]) == 2
    assert "unknown format 'kitti'" in capsys.readouterr().err


def test_the_course_robots_keep_the_reports_settings_and_the_datasets_get_theirs():
    course = tuned_config(preset("botlab-w18"), sensor_model="endpoint")
    assert (course.proposal, course.field_cell_factor, course.grow_map) == ("odometry", 1, "travel")
    assert course.resample_threshold is None  # the report's filter resamples at every scan
    assert course.action is None and course.sensor.model == "endpoint"
    assert tuned_config(preset("botlab-w18")).sensor.model == "endpoint"
    radish = tuned_config(preset("radish-sick"), particles=7)
    assert (radish.proposal, radish.grow_map, radish.particles) == ("scan_matching", "scans", 7)
    assert radish.resample_threshold is None and radish.top_fraction == 1.0
    assert radish.sensor.model == "likelihood_field" and radish.sensor.sigma == 0.1
    assert not radish.sensor.interpolate
    # the improved proposal brings its own resampling and bilinear field, over the preset's
    improved = tuned_config(preset("radish-sick"), proposal="improved")
    assert (improved.proposal, improved.resample_threshold, improved.top_fraction) == ("improved", 0.5, 1.0)
    assert improved.sensor.interpolate and improved.sensor.sigma == 0.1
    assert tuned_config(preset("radish-sick"), proposal="improved", resample_threshold=0.3).resample_threshold == 0.3
    assert radish.action.k1 < 0.15
    # the building preset's matcher: the odometry's own error as its prior, a wider search when
    # the optimum lies on the window's edge; the default matcher searches no wider
    assert radish.matcher.prior_theta < MatcherParams().prior_theta
    assert radish.matcher.wide_angular_window == pytest.approx(math.pi)
    assert MatcherParams().wide_angular_window is None and MatcherParams().wide_linear_window is None
    assert tuned_config(preset("radish-sick"), sensor_model="endpoint").sensor.model == "endpoint"
    # the pose graph at flush is the building preset's alone
    assert radish.graph is not None and course.graph is None
    with pytest.raises(ValueError, match="unknown proposal"):
        SlamConfig(proposal="magic")
    with pytest.raises(ValueError, match="resampling threshold"):
        SlamConfig(resample_threshold=0.0)


INTEL_SCANS = 80
# seeds 0–9, 300 particles: median 0.093 m, worst 0.117 m (seed 3: 0.097 m); dead reckoning 8.3 m
GOLDEN_INTEL_M = 0.12


@pytest.fixture(scope="module")
def intel_start(tmp_path_factory):
    log = read_carmen(DATASETS["intel"]).first(INTEL_SCANS)
    path = tmp_path_factory.mktemp("carmen") / "intel-start.log"
    write_lcm(log, path, origin=f"carmen:intel (first {INTEL_SCANS} scans)")
    return path


@pytest.mark.reference
def test_the_improved_proposal_holds_the_start_of_intel(intel_start, capsys):
    """Seed 3, whose run the single-match proposal lost (3 m over the whole log): the first 80
    key frames, with the improved proposal and adaptive resampling, 300 particles."""
    assert main(["replay", str(intel_start), "--json", "--particles", "300", "--seed", "3",
                 "--proposal", "improved"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["scans"] == INTEL_SCANS
    slam, odometry = result["rmse"]["aligned"]["position"], result["odometry_rmse"]["aligned"]["position"]
    assert slam < GOLDEN_INTEL_M and odometry > 10 * slam
    (one_metre, *_) = result["relative_error"]
    (odometry_one_metre, *_) = result["odometry_relative_error"]
    assert one_metre["translation_rmse"] < 0.6 * odometry_one_metre["translation_rmse"]
    # adaptive resampling: N_eff falls below half the particles (and the filter resamples), and
    # never collapses (measured: min 142, mean 236 of 300)
    assert 20 < result["effective_size"]["min"] < 150 < result["effective_size"]["mean"]


def test_the_improved_proposal_leaves_a_students_action_model_its_say():
    """The proposal replaces the action model inside the reference loop, so with a student's
    action model the filter gets the scan-matched odometry and the student's code runs."""
    import types

    from mbot_lab.component_set import REFERENCES, ComponentSet
    from mbot_lab.nodes.slam_node import SlamNode
    from mbot_lab.slam import action_model

    students = types.ModuleType("students_action_model")
    students.__dict__.update({k: v for k, v in vars(action_model).items() if not k.startswith("__")})

    class WithStudentsActionModel(ComponentSet):
        def load(self, name):
            return students if name == "slam.action_model" else REFERENCES.load(name)

    robot = preset("radish-sick")
    config = tuned_config(robot, proposal="improved", particles=10)
    assert SlamNode(config, robot=robot)._improved is not None
    node = SlamNode(config, robot=robot, components=WithStudentsActionModel())
    assert node._improved is None and node._proposal is not None


def test_a_students_filter_gets_its_effective_size_from_its_weights(tmp_path, capsys):
    """N_eff is read off the weights, which the stub asks for, not off an attribute only the
    reference filter has."""
    import re

    from pathlib import Path

    from mbot_lab.paths import DATA_ROOT
    from mbot_lab.slam import particle_filter as reference_pf

    text = Path(reference_pf.__file__).read_text()
    text = re.sub(r"\n    @property\n    def effective_size\(self\).*?\n\n", "\n", text, flags=re.S)
    assert "def effective_size(" not in text
    (tmp_path / "slam").mkdir()
    (tmp_path / "slam" / "particle_filter.py").write_text(text)
    log = DATA_ROOT / "tests/data/logs/sweep_drive_square_10mx10m_5cm.log"
    assert main(["replay", str(log), "--json", "--student", "slam.particle_filter",
                 "--submission", str(tmp_path)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert 0 < result["effective_size"]["min"] <= result["effective_size"]["mean"] <= 1000
