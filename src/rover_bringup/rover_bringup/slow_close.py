"""A close or shutdown that hangs says where: every thread's stack on stderr (no rclpy).

The recorder's close and each rover-bringup child's shutdown run inside :func:`stack_dump_if_slow`:
if they take longer than :data:`CLOSE_STACK_DUMP_S`, :mod:`faulthandler` prints every thread's
stack, before the supervisor's SIGKILL (``supervisor.SHUTDOWN_GRACE_S``) ends the process.
"""

from __future__ import annotations

import faulthandler
from collections.abc import Iterator
from contextlib import contextmanager

#: Seconds a close may take before every thread's stack is printed; below the SIGKILL grace.
CLOSE_STACK_DUMP_S = 5.0

__all__ = ["CLOSE_STACK_DUMP_S", "stack_dump_if_slow"]


@contextmanager
def stack_dump_if_slow(seconds: float = CLOSE_STACK_DUMP_S) -> Iterator[None]:
    """Print every thread's stack on stderr if the block is still running after ``seconds``."""
    faulthandler.dump_traceback_later(seconds)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()
