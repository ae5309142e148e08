"""Blocks of work computed by a few threads side by side, their results in order (the spectrogram's blocks,
:func:`.onsets.onset_bands`): numpy and scipy's FFT let go of the interpreter, so two blocks run on two
processors."""

from __future__ import annotations

import collections
import concurrent.futures
import os

#: Most threads computing blocks side by side (at most the processors).
MAX_THREADS = 2


def in_threads(fn, items, parallel: bool):
    """``fn(item)`` of each item, in order, computed by up to :data:`MAX_THREADS` threads at once when ``parallel``
    (numpy and scipy's FFT let go of the interpreter, so two blocks of the spectrogram run on two processors);
    at most that many are in flight, so an exception raised by the caller between two results (a progress
    callback that cancels) waits for those only."""
    workers = min(MAX_THREADS, os.cpu_count() or 1, len(items)) if parallel else 1
    if workers <= 1:
        yield from map(fn, items)
        return
    with concurrent.futures.ThreadPoolExecutor(workers) as pool:
        pending = collections.deque()
        for item in items:
            pending.append(pool.submit(fn, item))
            if len(pending) >= workers:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()


__all__ = ["in_threads", "MAX_THREADS"]
