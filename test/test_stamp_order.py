"""The flight tracker's measurements in stamp order when it lags (ros/stamp_order.py):
over real DDS (two nodes of one process, loopback), messages already waiting on two
topics are handed on by their stamps, whichever subscription the executor serves first,
and nothing that has not come is waited for."""

from __future__ import annotations

import contextlib

import pytest

pytestmark = pytest.mark.ros


def _fix(stamp_s: float):
    from sensor_msgs.msg import NavSatFix
    m = NavSatFix()
    m.header.stamp.sec = int(stamp_s)
    m.header.stamp.nanosec = int(round((stamp_s - int(stamp_s)) * 1e9))
    return m


def _spin_until(ex, cond, what: str, deadline_s: float = 120.0) -> None:
    """Spin until ``cond()``; the deadline only ends a run that hangs (a message that
    never comes), far above any machine's time for these few messages."""
    import time
    end = time.monotonic() + deadline_s
    while not cond():
        assert time.monotonic() < end, f"not within {deadline_s} s: {what}"
        ex.spin_once(timeout_sec=0.1)


@contextlib.contextmanager
def _loopback(name: str):
    """A sending node and a receiving one in a context of their own (loopback DDS, a
    domain of the harness's), their executor, and the reliable keep-all QoS the
    tracker's inputs use."""
    import rclpy
    from harness import next_domain_id
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=next_domain_id())
    qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL,
                     reliability=ReliabilityPolicy.RELIABLE)
    try:
        tx = rclpy.create_node(f"{name}_tx", context=ctx)
        rx = rclpy.create_node(f"{name}_rx", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(tx)
        ex.add_node(rx)
        yield tx, rx, ex, qos
        ex.shutdown()
    finally:
        rclpy.shutdown(context=ctx)


def test_waiting_measurements_are_handed_on_by_their_stamps():
    from rclpy.duration import Duration
    from sensor_msgs.msg import NavSatFix

    from sounding_ros.ros.stamp_order import StampOrder
    with _loopback("stamp_order") as (tx, rx, ex, qos):
        got: list[tuple[str, float]] = []
        order = StampOrder()
        for topic in ("a", "b"):
            order.add(lambda cb, t=topic: rx.create_subscription(NavSatFix, t, cb, qos),
                      lambda m, t=topic: got.append(
                          (t, m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)))
        pubs = {t: tx.create_publisher(NavSatFix, t, qos) for t in ("a", "b")}
        for p in pubs.values():                 # matched (a condition, spun for)
            _spin_until(ex, lambda p=p: p.get_subscription_count() >= 1, "matched")
        # the tracker behind: on "a" a fix of 2 s and one of 3 s, on "b" one of 1 s and
        # one of 2.5 s, all waiting before the executor serves any
        for t, s in (("a", 2.0), ("a", 3.0), ("b", 1.0), ("b", 2.5)):
            pubs[t].publish(_fix(s))
        for p in pubs.values():
            # in the subscriber's history, waiting (the deadline only ends a hung run)
            assert p.wait_for_all_acked(Duration(seconds=60))
        _spin_until(ex, lambda: len(got) >= 4, "four handed on")
        assert got == [("b", 1.0), ("a", 2.0), ("b", 2.5), ("a", 3.0)], got
        # one callback; one handed on ahead of one taken before it (b's 1 s fix ahead
        # of a's 2 s one, which the executor served first)
        assert order.batches == 1 and order.reordered == 1
        # one that comes after a later one was handed on is not waited for: it goes on
        # alone, late (the filter says so)
        pubs["b"].publish(_fix(1.5))
        _spin_until(ex, lambda: len(got) >= 5, "the fifth handed on")
        assert got[-1] == ("b", 1.5)


def test_more_waiting_than_one_callback_hands_on_is_merged_by_stamp_all_the_same():
    # a tracker far behind (a 20x rehearsal beside the test suite, 25 Dec 2026): about
    # 600 waiting on each of three topics, more than one callback hands on. The first
    # version filled its batch topic by topic, and the third topic's waited behind the
    # others' until late (239-415 radar tracks of 882 refused).
    from rclpy.duration import Duration
    from sensor_msgs.msg import NavSatFix

    from sounding_ros.ros.stamp_order import MAX_BATCH, StampOrder
    topics = ("fix", "vel", "radar")
    n = MAX_BATCH // 2                      # each: three of them are 1.5 bounds
    with _loopback("stamp_order_many") as (tx, rx, ex, qos):
        got: list[tuple[float, int]] = []
        order = StampOrder()
        for i, topic in enumerate(topics):
            order.add(lambda cb, t=topic: rx.create_subscription(NavSatFix, t, cb, qos),
                      lambda m, i=i: got.append(
                          (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, i)))
        order.wake = rx.create_guard_condition(order.resume).trigger
        pubs = [tx.create_publisher(NavSatFix, t, qos) for t in topics]
        for p in pubs:
            _spin_until(ex, lambda p=p: p.get_subscription_count() >= 1, "matched")
        # each epoch at 0.5 s: a fix, its velocity and a radar track, all waiting
        for j in range(n):
            for p in pubs:
                p.publish(_fix(0.5 * j))
        for p in pubs:
            assert p.wait_for_all_acked(Duration(seconds=120))
        _spin_until(ex, lambda: len(got) >= 3 * n, f"{3 * n} handed on")
        want = [(0.5 * j, i) for j in range(n) for i in range(len(topics))]
        assert got == want, next(((k, g, w) for k, (g, w) in enumerate(zip(got, want))
                                  if g != w), None)
        assert order.batches >= 2           # one callback could not hand on them all


def test_what_one_callback_holds_past_its_bound_goes_on_at_the_wake():
    # one topic, one more waiting than a callback hands on: the executor's callback
    # takes all of them (the last held, the topic's queue empty, so no callback of the
    # executor comes for it); only the wake hands it on
    from rclpy.duration import Duration
    from sensor_msgs.msg import NavSatFix

    from sounding_ros.ros.stamp_order import MAX_BATCH, StampOrder
    n = MAX_BATCH + 1
    with _loopback("stamp_order_wake") as (tx, rx, ex, qos):
        got: list[float] = []
        woken: list[int] = []
        order = StampOrder()
        order.add(lambda cb: rx.create_subscription(NavSatFix, "fix", cb, qos),
                  lambda m: got.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9))
        guard = rx.create_guard_condition(lambda: (woken.append(len(got)), order.resume()))
        order.wake = guard.trigger
        pub = tx.create_publisher(NavSatFix, "fix", qos)
        _spin_until(ex, lambda: pub.get_subscription_count() >= 1, "matched")
        for j in range(n):
            pub.publish(_fix(0.5 * j))
        assert pub.wait_for_all_acked(Duration(seconds=120))
        _spin_until(ex, lambda: len(got) >= n, f"{n} handed on")
        assert got == [0.5 * j for j in range(n)]
        assert woken == [MAX_BATCH], woken  # the bound's one held, at the one wake
