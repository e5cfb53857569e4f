"""Tell a stall of the supervising process from a silent device (no rclpy).

A heartbeat consumer that runs late after its own process was stalled finds every heartbeat
old, though the device's heartbeats may be waiting in the receive queue, unread. The master's
supervision (:meth:`rover_driver.canopen.drive.Cia402Master.check`) asks :class:`StallGate`
before it judges the link: a check that comes more than ``limit_s`` (wall clock) after the
previous one leaves the link to the next check, once, so the receive thread can deliver what
came meanwhile; a device that is really silent is then lost one check later.
"""

from __future__ import annotations

import time
from typing import Callable


class StallGate:
    """Whether this check follows a stall of the process (at most once in a row)."""

    def __init__(self, limit_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.limit_s = float(limit_s)
        self._clock = clock
        self._last: float | None = None
        self._deferred = False

    def reset(self) -> None:
        """Forget the last check (the device is not supervised now)."""
        self._last = None

    def defer(self) -> bool:
        """True when the link's verdict should wait for the next check."""
        now = self._clock()
        last, self._last = self._last, now
        stalled = last is not None and now - last > self.limit_s
        self._deferred = stalled and not self._deferred
        return self._deferred
