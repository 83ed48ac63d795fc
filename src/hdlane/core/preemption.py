"""Stopping cleanly when a scheduler asks: SLURM (and most batch systems) send SIGTERM when a job
is preempted or reaches its time limit, then SIGKILL after a grace period (SLURM's default
KillWait is 30 s).

Long jobs (detector and generator training, synthesis) run their loop inside
:func:`stop_on_sigterm`. The signal only sets a flag; the loop looks at it at its next step
boundary, writes its checkpoint and raises :class:`Preempted`, so the job exits non-zero within a
step and the rerun resumes from the checkpoint instead of from the start.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator


class Preempted(RuntimeError):
    """The job was asked to stop (SIGTERM) and has saved what a rerun resumes from."""


class StopFlag:
    def __init__(self) -> None:
        self.signal: int | None = None

    @property
    def requested(self) -> bool:
        return self.signal is not None

    def stop(self, what: str) -> Preempted:
        """The exception to raise once ``what`` (the saved state) is on disk."""
        name = signal.Signals(self.signal).name if self.signal else "a stop request"
        return Preempted(f"stopped on {name}; {what}; run the job again to resume")


@contextlib.contextmanager
def stop_on_sigterm() -> Iterator[StopFlag]:
    """A flag set by SIGTERM while the block runs; the previous handler is restored after it.
    Outside the main thread (no signal handlers there) the flag simply never fires."""
    flag = StopFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):  # noqa: ARG001 - signal handler signature
        flag.signal = signum
        print(f"received {signal.Signals(signum).name}: stopping at the next step boundary", flush=True)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGTERM, previous)
