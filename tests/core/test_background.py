"""The named background pools (rollersim.core.background)."""

import threading

from rollersim.core import background


def test_one_pool_per_name_whose_threads_say_what_they_do():
    first = background.pool("test-probe", 2)
    assert background.pool("test-probe", 2) is first  # made once per process
    assert background.pool("test-other") is not first
    name = first.submit(lambda: threading.current_thread().name).result()
    assert name.startswith("rollersim-test-probe")
