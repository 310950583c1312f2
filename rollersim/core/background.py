"""Background threads for work a command starts early and waits for later (compiles, the wind, a subprocess).

`pool(name, workers)` is one named `ThreadPoolExecutor` per process, made on first use: a command that never
starts background work makes no threads.
"""

from __future__ import annotations

import concurrent.futures
import functools


@functools.cache
def pool(name: str, workers: int = 1) -> concurrent.futures.ThreadPoolExecutor:
    """The process's pool `name` of `workers` threads (their names start ``rollersim-{name}``)."""
    return concurrent.futures.ThreadPoolExecutor(workers, thread_name_prefix=f"rollersim-{name}")
