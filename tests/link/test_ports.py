"""The reconnect policy shared by the Pico link and the RPLidar driver."""

import pytest

from mbot_lab.link.ports import Reconnect


def test_reconnect_tries_at_its_interval_and_gives_up_after_its_timeout():
    policy = Reconnect(interval=0.25, timeout=1.0)
    assert not policy.due(100.0)              # nothing was lost
    policy.lost(100.0)
    assert not policy.due(100.1) and policy.due(100.3) and not policy.due(100.4)
    assert policy.expired(100.9) is None
    assert policy.expired(101.2) == pytest.approx(1.2)
    assert policy.lost_at is None and not policy.due(102.0)   # a final loss is forgotten


def test_a_recovered_port_never_expires_and_no_timeout_means_retry_for_ever():
    policy = Reconnect(interval=0.25, timeout=1.0)
    policy.lost(200.0)
    policy.recovered()
    assert policy.expired(300.0) is None and not policy.due(300.0)
    forever = Reconnect(interval=0.25, timeout=None)
    forever.lost(0.0)
    assert forever.expired(1e9) is None and forever.due(1e9)
