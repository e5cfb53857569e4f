"""stack_dump_if_slow: a block that outlasts its limit prints every thread's stack, one that
ends in time prints nothing (each in a child process: faulthandler writes to its stderr)."""

import subprocess
import sys

CHILD = """
import threading, time
from rover_bringup.slow_close import stack_dump_if_slow
threading.Thread(target=time.sleep, args=(5.0,), name="worker", daemon=True).start()
with stack_dump_if_slow({limit}):
    time.sleep({block})
"""


def _stderr(limit_s: float, block_s: float) -> str:
    code = CHILD.format(limit=limit_s, block=block_s)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stderr
    return proc.stderr


def test_a_block_past_its_limit_prints_every_threads_stack():
    err = _stderr(0.2, 1.0)
    assert "Timeout (0:00:00.200000)!" in err, err
    assert err.count("Thread 0x") >= 2, err  # the main thread and the worker
    assert "in <module>" in err, err


def test_a_block_within_its_limit_prints_nothing():
    # the timer is cancelled when the block ends: nothing comes out later, at exit either
    assert _stderr(2.0, 0.05) == ""
