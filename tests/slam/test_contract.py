"""Every SLAM stub offers the reference's names with the same signatures, and says it is a stub."""

import inspect

import numpy as np
import pytest

from mbot_lab.components import Registry, public_api, reference_module
from mbot_lab.errors import StubNotImplemented

SLAM = ["slam.mapping", "slam.action_model", "slam.sensor_model", "slam.resampling",
        "slam.particle_filter"]


@pytest.mark.parametrize("name", SLAM)
def test_stub_matches_reference(name):
    import importlib

    stub = importlib.import_module(f"assignments.{name}")
    ref = public_api(reference_module(name))
    got = public_api(stub)
    assert set(got) == set(ref)
    for attr, obj in ref.items():
        if inspect.isfunction(obj):
            assert inspect.signature(got[attr]) == inspect.signature(obj), attr
            assert got[attr].__doc__, f"{name}.{attr} needs a docstring"


def test_an_unfilled_stub_is_reported_as_a_sentence():
    registry = Registry.from_spec("slam.resampling")
    module = registry.load("slam.resampling")
    with pytest.raises(StubNotImplemented, match="slam.resampling is still the stub"):
        module.low_variance_resample(np.zeros((3, 3)), np.ones(3), np.random.default_rng(0))
