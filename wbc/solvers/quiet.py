"""Keep a solver library's console notes off the process's standard output.

OSQP 1.x prints "Polishing not needed - no active set detected at optimal point" on most
ticks whose QP has no active constraint, whatever ``verbose`` says. It prints through
Python's ``sys.stdout`` (``PySys_WriteStdout``), so during the call ``sys.stdout`` is a sink
that discards what it is given. A controller must not write to stdout: it may carry a
protocol, or be read by a 1 kHz logger.

``sys.stdout`` is process-wide: the swap is serialised by a lock, and text another thread
prints during the few microseconds of a solve is discarded too.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

_LOCK = threading.Lock()


class _Sink:
    """A text stream that accepts and drops everything."""

    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        pass


_SINK = _Sink()


@contextmanager
def stdout_silenced() -> Iterator[None]:
    """``sys.stdout`` discards what is written to it inside the block."""
    with _LOCK:
        saved: TextIO = sys.stdout
        sys.stdout = _SINK
        try:
            yield
        finally:
            sys.stdout = saved
