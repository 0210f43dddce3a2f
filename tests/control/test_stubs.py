"""The stubs of this area expose the reference's names, and say what to write."""

import importlib

import pytest

from mbot_lab.components import Registry
from mbot_lab.config import preset
from mbot_lab.errors import StubNotImplemented
from mbot_lab.messages import Encoders

COMPONENTS = ["control.pid", "control.calibration", "control.wheel_speed", "control.body_frame",
              "control.motion", "odometry.odometry", "odometry.gyrodometry"]


@pytest.mark.parametrize("name", COMPONENTS)
def test_stub_exports_what_the_reference_exports_in_its_order(name):
    """(Each name's signature is held to the reference's in tests/test_components.py.)"""
    reference = importlib.import_module(f"mbot_lab.{name}")
    stub = importlib.import_module(f"assignments.{name}")
    assert list(stub.__all__) == list(reference.__all__)


def test_unfilled_stub_names_the_file_to_write(pristine_stubs):
    odometry = Registry(frozenset({"odometry.odometry"}), pristine_stubs).load("odometry.odometry")
    odo = odometry.Odometry(preset("mbot-classic"))
    with pytest.raises(StubNotImplemented, match=r"Odometry.update\(\) in .*odometry.py"):
        odo.update(Encoders(0, 0, 0, 0, 0))


def test_simulated_pico_runs_the_students_odometry(pristine_stubs):
    from mbot_lab.sources.sim import SimSource

    sim = SimSource("square", registry=Registry(frozenset({"odometry.odometry"}), pristine_stubs),
                    lidar=False)
    with pytest.raises(StubNotImplemented, match="odometry.odometry is still the stub"):
        sim.run(0.1)
