"""The flight tracker's measurements in the order of their stamps when it lags.

The filter takes measurements in time order and refuses one older than its present
time (late: out of order, not re-processed). rclpy's executor serves the subscriptions
that are ready in the order they were made, one message each, not in the order the
messages were stamped: a tracker that falls behind (a busy machine, an accelerated
rehearsal) with a GNSS fix and a radar track both waiting takes the fix first, and the
radar track of half a second before it is then late. In a 20x rehearsal on a loaded
2-core machine that refused 959 of 966 radar tracks (docs/tracking.md, section 9).

:class:`StampOrder` merges what is waiting by stamp: when a measurement's callback
runs, it holds the oldest message taken from each measurement subscription (the
executor's own ``take_message``: a subscription emptied here is skipped by the
executor) and hands on the one with the earliest stamp (ties in the subscriptions'
order: a fix before its velocity), then takes that subscription's next. Nothing waits
for what has not come: a subscription found empty is not waited for, so a measurement
that arrives after a later one was handed on is still late, and said.

At most ``MAX_BATCH`` are handed on in one callback (a bound on one callback's time:
the executor may still run the callbacks of every ready measurement topic before the
node's timer); the ones held then go on from the ``wake`` the node gives (a guard
condition's trigger). The first version filled a batch of
``MAX_BATCH`` subscription by subscription and sorted it: with more than that waiting
(about 600 on each of three topics, a 20x rehearsal beside the test suite, 25 Dec
2026), the fixes and velocities filled it and the radar tracks waited behind them
until late, 239-415 of 882 refused.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

from rclpy.exceptions import InvalidHandle

__all__ = ["StampOrder"]

#: the most messages handed on in one callback (a bound on its time, not a limit that
#: drops: what is held goes on at the next wake)
MAX_BATCH = 1000


def _stamp_ns(msg: Any) -> int:
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


class StampOrder:
    """The measurement subscriptions of a node, and their handlers.

    ``wake``, set by the node once its guard condition exists, asks for a later call of
    :meth:`resume` (the executor's); without it a callback hands on all that waits,
    with no bound. Only the heads of the topics are compared: within one topic the
    messages go on in the order they came."""

    def __init__(self, wake: Callable[[], None] | None = None) -> None:
        self._subs: list[tuple[Any, Callable[[Any], None]]] = []
        self._held: list[deque[tuple[int, int, Any]]] = []   # (stamp, seq, msg) each
        self._seq = 0
        self.wake = wake
        self.batches = self.reordered = 0   # callbacks handing on more than one; reordered

    def add(self, subscribe: Callable[[Callable[[Any], None]], Any],
            handler: Callable[[Any], None]) -> Any:
        """``subscribe(callback)`` makes the subscription (its callback this merge's
        door); ``handler(msg)`` is what each message is given to, in stamp order."""
        index = len(self._subs)
        self._subs.append((None, handler))
        self._held.append(deque())
        sub = subscribe(lambda msg: self.take(msg, index))
        self._subs[index] = (sub, handler)
        return sub

    def _queued(self, sub: Any) -> Any:
        try:
            with sub.handle:
                got = sub.handle.take_message(sub.msg_type, sub.raw)
        except InvalidHandle:               # destroyed meanwhile: nothing to take
            return None
        return None if got is None else got[0]

    def _hold(self, k: int, msg: Any) -> None:
        self._held[k].append((_stamp_ns(msg), self._seq, msg))
        self._seq += 1

    def take(self, msg: Any, index: int) -> None:
        """One message from the executor, and those waiting beside it, by stamp."""
        self._hold(index, msg)
        self._merge()

    def resume(self) -> None:
        """Go on with what a callback held past ``MAX_BATCH`` (the wake's callback)."""
        self._merge()

    def _merge(self) -> None:
        handed = 0
        try:
            while True:
                for k, (sub, _) in enumerate(self._subs):
                    if not self._held[k] and sub is not None:
                        m = self._queued(sub)
                        if m is not None:
                            self._hold(k, m)
                live = [k for k, h in enumerate(self._held) if h]
                if not live:
                    break
                if handed >= MAX_BATCH and self.wake is not None:
                    break                   # the rest at the next wake (finally)
                k = min(live, key=lambda k: (self._held[k][0][0], k))
                _, seq, m = self._held[k].popleft()
                # the executor would have served an older-taken one first
                self.reordered += any(h[0][1] < seq for h in self._held if h)
                handed += 1
                self._subs[k][1](m)
        finally:
            # what is held (past the bound, or behind a handler that raised) goes on
            # at the next wake, whether or not another message comes
            if self.wake is not None and any(self._held):
                try:
                    self.wake()
                except InvalidHandle:       # the node is being destroyed
                    pass
            if handed > 1:
                self.batches += 1
