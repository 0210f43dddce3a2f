"""Driving with the motion controller: the drive square meets the report's bound; routes record."""

import pytest

from mbot_lab.cli import main
from mbot_lab.errors import MbotLabError
from mbot_lab.logs.info import summarize
from mbot_lab.experiments.drive_route import drive_route
from mbot_lab.experiments.drive_square import drive_square
from mbot_lab.sim.routes import route_path


@pytest.mark.reference
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_drive_square_closes_within_3cm_and_5deg_while_odometry_drifts(seed):
    result = drive_square(seed=seed)
    assert result["completed"]
    assert result["distance_m"] == pytest.approx(16.0, rel=0.02)
    assert result["final_error"]["position_m"] <= 0.03
    assert result["final_error"]["heading_rad"] <= 0.0873
    assert result["odometry_drift_m"] >= 0.005


def test_route_headings_point_along_the_next_leg():
    path = route_path([[1, 0], [1, 1], [0, 1]])
    assert path[0, 2] == pytest.approx(1.5708, abs=1e-4)
    assert path[1, 2] == pytest.approx(3.1416, abs=1e-4)
    assert path[2, 2] == pytest.approx(3.1416, abs=1e-4)


@pytest.mark.reference
def test_drive_route_records_a_log_with_every_channel(tmp_path):
    log = tmp_path / "route.log"
    result = drive_route("obstacles", seed=0, duration_s=6.0, record=log)
    assert result["distance_m"] > 0.5
    summary = summarize(log)
    channels = summary.channels
    for name in ("LIDAR", "MBOT_ENCODERS", "MBOT_IMU", "ODOMETRY", "TRUE_POSE", "MBOT_MOTOR_COMMAND"):
        assert channels[name].count > 0 and channels[name].damaged == 0
    assert channels["TRUE_POSE"].rate_hz == pytest.approx(100, rel=0.02)


@pytest.mark.reference
def test_commands_print_json(tmp_path, capsys):
    import json

    log = tmp_path / "sim.log"
    assert main(["sim", "--world", "square", "--seed", "1", "--duration", "3", "--record", str(log),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["events"] > 0 and out["sim_time_s"] == pytest.approx(3.0)
    assert main(["log", "info", str(log), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["channels"]["TRUE_POSE"]["count"] == 300

    assert main(["drive-square", "--size", "0.5", "--loops", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"position_m", "heading_rad"} <= set(out["final_error"]) and "odometry_drift_m" in out

    assert main(["step-test", "--wheel", "0.3", "--duration", "1", "--json",
                 "--csv", str(tmp_path / "w.csv")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["left"]["steady_state_error"] == pytest.approx(0.0, abs=0.01)
    assert (tmp_path / "w.csv").read_text().startswith("t_s,left_m_s,right_m_s")

    cal = tmp_path / "cal.toml"
    assert main(["calibrate", "--out", str(cal), "--step", "0.1", "--hold", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["lines"]["left_forward"]["r2"] > 0.99 and cal.exists()
    assert main(["drive-square", "--loops", "1", "--calibration", str(cal), "--json"]) == 0
    capsys.readouterr()
    assert main(["sim", "--world", "nowhere"]) == 2
    assert "unknown world" in capsys.readouterr().err


@pytest.mark.reference
def test_logs_carry_the_gyro_in_the_firmwares_deg_per_s(tmp_path):
    from mbot_lab.bus import Bus
    from mbot_lab.logs.codec import decode, decode_lcm
    from mbot_lab.logs.eventlog import read_events
    from mbot_lab.messages import MBOT_MOTOR_COMMAND, MotorCommand
    from mbot_lab.sim.recorder import Recorder
    from mbot_lab.sources.sim import SimSource

    sim = SimSource("square", lidar=False)
    bus = Bus()
    sim.attach(bus)
    with Recorder(bus, tmp_path / "spin.log", lambda: sim.utime, sim.robot.gyro_units):
        bus.publish(MBOT_MOTOR_COMMAND, MotorCommand(0, 0.0, 1.0))
        sim.run(0.9)
    events = [e for e in read_events(tmp_path / "spin.log") if e.channel == "MBOT_IMU"]
    raw, stack = decode_lcm("MBOT_IMU", events[-1].data), decode("MBOT_IMU", events[-1].data)
    assert raw.gyro[2] == pytest.approx(57.3, abs=5.0)          # deg/s on the wire
    assert stack.gyro[2] == pytest.approx(1.0, abs=0.1)         # rad/s in the stack


@pytest.mark.reference
def test_drive_square_gyrodometry_and_calibration_reach_the_simulated_pico(tmp_path, capsys):
    """Both options used to be parsed and dropped: the same seed must now drive differently."""
    import json

    def drive(*options):
        assert main(["drive-square", "--size", "0.5", "--loops", "1", "--json", *options]) == 0
        return json.loads(capsys.readouterr().out)

    nominal = drive()
    gyro = drive("--gyrodometry")
    assert gyro["gyrodometry"] is True and nominal["gyrodometry"] is False
    assert gyro["odometry_heading_drift_rad"] != nominal["odometry_heading_drift_rad"]
    assert gyro["final_error"] != nominal["final_error"]

    cal = tmp_path / "cal.toml"
    assert main(["calibrate", "--out", str(cal), "--step", "0.25", "--hold", "0.3"]) == 0
    capsys.readouterr()
    calibrated = drive("--calibration", str(cal))
    assert calibrated["calibration"] == str(cal)
    assert calibrated["final_error"] != nominal["final_error"]
    assert calibrated["odometry_drift_m"] != nominal["odometry_drift_m"]


@pytest.mark.reference
def test_a_world_without_a_route_stands_still_or_is_refused(capsys):
    still = drive_route("maze", seed=0, duration_s=2.0, still=True, lidar=False)
    assert still["drive"] == "still" and still["laps"] == 0 and still["waypoint"] is None
    assert still["distance_m"] < 1e-3 and "MBOT_MOTOR_COMMAND" not in still["messages"]
    with pytest.raises(MbotLabError, match="'maze' has no route to drive"):
        drive_route("maze", seed=0, duration_s=2.0, lidar=False)
    assert main(["sim", "--world", "maze", "--drive", "route", "--duration", "1"]) == 2
    assert "no route to drive (use --drive still)" in capsys.readouterr().err
