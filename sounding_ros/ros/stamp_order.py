"""The flight tracker's measurements in the order of their stamps when it lags.

The filter takes measurements in time order and refuses one older than its present
time (late: out of order, not re-processed). rclpy's executor serves the subscriptions
that are ready in the order they were made, one message each, not in the order the
messages were stamped: a tracker that falls behind (a busy machine, an accelerated
rehearsal) with a GNSS fix and a radar track both waiting takes the fix first, and the
radar track of half a second before it is then late. In a 20x rehearsal on a loaded
2-core machine that refused 959 of 966 radar tracks (docs/tracking.md, section 9).

:class:`StampOrder` makes what is waiting one batch: when a measurement's callback
runs, the messages already queued on every measurement subscription are taken too (the
executor's own ``take_message``: a subscription emptied here is skipped by the
executor), and the batch is handed on by stamp (ties in the subscriptions' order: a
fix before its velocity). Nothing waits for what has not come: a measurement that
arrives after a later one was taken is still late, and said.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.exceptions import InvalidHandle

__all__ = ["StampOrder"]

#: the most messages one batch takes from the queues (a bound on its time, not a limit
#: that drops: what is left is served by the executor next)
MAX_BATCH = 1000


def _stamp_ns(msg: Any) -> int:
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


class StampOrder:
    """The measurement subscriptions of a node, and their handlers."""

    def __init__(self) -> None:
        self._subs: list[tuple[Any, Callable[[Any], None]]] = []
        self.batches = self.reordered = 0       # batches of more than one; reordered

    def add(self, subscribe: Callable[[Callable[[Any], None]], Any],
            handler: Callable[[Any], None]) -> Any:
        """``subscribe(callback)`` makes the subscription (its callback this batch's
        door); ``handler(msg)`` is what each message is given to, in stamp order."""
        index = len(self._subs)
        self._subs.append((None, handler))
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

    def take(self, msg: Any, index: int) -> None:
        """One message from the executor, and those waiting behind it, by stamp."""
        batch = [(_stamp_ns(msg), index, 0, msg)]
        for k, (sub, _) in enumerate(self._subs):
            while sub is not None and len(batch) < MAX_BATCH:
                m = self._queued(sub)
                if m is None:
                    break
                batch.append((_stamp_ns(m), k, len(batch), m))
        if len(batch) > 1:
            self.batches += 1
            ordered = sorted(batch, key=lambda b: b[:3])
            self.reordered += sum(a is not b for a, b in zip(ordered, batch))
            batch = ordered
        for _, k, _, m in batch:
            self._subs[k][1](m)
