"""The synchronous bus delivers in order, in the publisher's thread."""

import threading

from mbot_lab.bus import Bus


def test_subscribers_run_in_order_before_publish_returns():
    bus, seen = Bus(), []
    bus.subscribe("A", lambda msg: seen.append(("first", msg)))
    bus.subscribe("A", lambda msg: seen.append(("second", msg)))
    bus.subscribe_all(lambda channel, msg: seen.append(("observer", channel, msg)))
    bus.publish("A", 1)
    assert seen == [("first", 1), ("second", 1), ("observer", "A", 1)]
    assert bus.counts["A"] == 1


def test_handlers_may_publish_and_unsubscribe():
    bus, seen = Bus(), []
    bus.subscribe("A", lambda msg: bus.publish("B", msg + 1))
    stop = bus.subscribe("B", seen.append)
    bus.publish("A", 1)
    stop()
    bus.publish("A", 5)
    assert seen == [2]


def test_delivery_is_in_the_publishing_thread():
    bus, threads = Bus(), []
    bus.subscribe("A", lambda msg: threads.append(threading.get_ident()))
    bus.publish("A", None)
    assert threads == [threading.get_ident()]
