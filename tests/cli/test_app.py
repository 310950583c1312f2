"""The ``rollersim`` process: what `rollersim.cli.app.main` sets up before a command runs."""

import os
import subprocess
import sys

_PROBE = """
import os, sys
from rollersim.cli import app
app._dispatch = lambda argv: print(os.environ.get("OPENBLAS_NUM_THREADS")) or 0
sys.argv = ["rollersim", "simulate"]
app.main()
"""


def _blas_threads(env: dict) -> str:
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, check=True)
    return out.stdout.strip()


def test_the_process_runs_blas_on_one_thread_unless_the_user_says_otherwise():
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    assert _blas_threads(env) == "1"
    assert _blas_threads(env | {"OPENBLAS_NUM_THREADS": "2"}) == "2"
