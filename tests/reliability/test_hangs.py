"""No hang: every external process and every wait is bounded, and SIGINT or SIGTERM always ends a run.

A compiler that never finishes is stopped and the run goes on in CasADi's VM; a signal ends a run within the
2 s promised wherever it waits (a compiler, a library call, a Dask scheduler that does not answer), never once
its results are written; a Dask scheduler address is checked before anything connects. The 2 s and 10 s
below are the promises under test (README, Reliability), not performance figures; the other timeouts are
safety bounds. Network peers are on 127.0.0.1 only.
"""

from __future__ import annotations

import contextlib
import http.server
import json
import os
import random
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import casadi as ca
import pytest

from rollersim.blade import params
from rollersim.cli import app as cli
from rollersim.core import artefacts
from rollersim.core.validation import InputError
from rollersim.loads.synthetic import synthetic_load
from rollersim.optimize import sweep as sw
from rollersim.optimize.problem import Problem

REPO = Path(__file__).resolve().parents[2]
#: The files of a `simulate` set.
SIMULATE_SET = [".rollersim-output.json", "controlled.nc", "response.png", "uncontrolled.nc"]
#: Safety bound of a whole command in these tests (s): a loaded CI machine imports for seconds.
SAFETY_S = 300


def _env(**extra: str) -> dict[str, str]:
    # PYTHONUNBUFFERED: the tests act on stdout lines as the command prints them.
    env = {k: v for k, v in os.environ.items() if k != "ROLLERSIM_CC_TIMEOUT"}
    return {**env, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1", **extra}


def _rollersim(*args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "rollersim.cli.app", *args],
        env=env or _env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


class _Lines:
    """The stdout and stderr of a process, read as they come (so that a test can act on a line)."""

    def __init__(self, proc: subprocess.Popen):
        self.proc = proc
        self.t0 = time.monotonic()
        self.out: list[str] = []
        self.err: list[str] = []
        self._readers = [
            threading.Thread(target=self._read, args=(proc.stdout, self.out), daemon=True),
            threading.Thread(target=self._read, args=(proc.stderr, self.err), daemon=True),
        ]
        for r in self._readers:
            r.start()

    @staticmethod
    def _read(stream, lines: list[str]) -> None:
        lines.extend(stream)  # line by line, as they come

    def wait_for(self, predicate, timeout: float = SAFETY_S, *, or_end: bool = False) -> None:
        """Wait until `predicate()`; with `or_end`, the end of the process will do as well."""
        end = time.monotonic() + timeout
        while not predicate():
            if self.proc.poll() is not None:
                if or_end:
                    return
                raise AssertionError(f"the run ended first: {''.join(self.err)}")
            if time.monotonic() > end:
                raise AssertionError(f"not seen within {timeout} s: {''.join(self.err)}")
            time.sleep(0.01)

    def finish(self, timeout: float = SAFETY_S) -> tuple[int, str, str]:
        rc = self.proc.wait(timeout=timeout)
        for r in self._readers:
            r.join(timeout=timeout)
        self.proc.stdout.close()
        self.proc.stderr.close()
        return rc, "".join(self.out), "".join(self.err)


def _signal_and_time(lines: _Lines, sig: int) -> tuple[int, str, str, float]:
    """Send `sig`, wait for the end; (status, stdout, stderr, seconds from the signal to the end)."""
    t0 = time.monotonic()
    lines.proc.send_signal(sig)
    try:
        lines.proc.wait(timeout=SAFETY_S)
    finally:
        lines.proc.kill()
    seconds = time.monotonic() - t0
    rc, out, err = lines.finish()
    return rc, out, err, seconds


def _handlers_installed(pid: int) -> bool:
    """rollersim's handlers are in place once SIGTERM is caught (SIGINT is caught by Python from the start)."""
    with contextlib.suppress(OSError), open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False


def _group_alive(pgid: int) -> bool:
    """Whether a process of group `pgid` still runs (a zombie, dead and waiting for init to reap it, does not)."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError):
            # pid (comm) state ppid pgrp ...: comm may hold spaces, so split after its closing parenthesis.
            state, _, pgrp = stat.read_text().rsplit(")", 1)[1].split()[:3]
            if int(pgrp) == pgid and state != "Z":
                return True
    return False


def _group_gone(pgid: int) -> bool:
    """The group ends at once; the kernel may take a moment to deliver its SIGKILL to every member."""
    end = time.monotonic() + 2.0
    while _group_alive(pgid):
        if time.monotonic() > end:
            return False
        time.sleep(0.01)
    return True


def _expected(sig: int) -> tuple[int, str]:
    return (143, "rollersim: interrupted (SIGTERM)") if sig == signal.SIGTERM else (130, "rollersim: interrupted")


@pytest.fixture
def sigint_not_ignored():
    """A shell's background job runs with SIGINT ignored, and its children inherit that: undo it here."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


# --- a compiler that never finishes -------------------------------------------------------------------


def _hung_compiler(tmp_path: Path) -> Path:
    """A C compiler that never finishes: it notes its process group and waits on a child, as a driver on cc1."""
    path = tmp_path / "hung-cc"
    path.write_text(f"#!/bin/sh\necho $$ >> {tmp_path / 'cc.pids'}\nsleep 1000 &\nwait\n")
    path.chmod(0o755)
    return path


def _pids(tmp_path: Path) -> list[int]:
    path = tmp_path / "cc.pids"
    return [int(p) for p in path.read_text().split()] if path.exists() else []


@pytest.fixture
def fresh_compiles(tmp_path, monkeypatch):
    """An empty compile cache and a process that has not warned or given up on a compiler yet."""
    monkeypatch.setenv("ROLLERSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(artefacts._Fallback, "warned", False)
    monkeypatch.setattr(artefacts, "_HUNG", set())
    return tmp_path / "cache"


def _square() -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function("rollersim_test_hang", [x], [x * x])


def test_a_hung_compiler_is_stopped_with_its_group_and_not_started_again(tmp_path, fresh_compiles, monkeypatch):
    cc = _hung_compiler(tmp_path)
    monkeypatch.setenv("CC", str(cc))
    monkeypatch.setenv("ROLLERSIM_CC_TIMEOUT", "1")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert artefacts.compile_library(_square()) is None
        assert artefacts.compile_library(_square()) is None  # the second compile does not wait again
    assert [str(w.message) for w in caught] == [
        f"the C compiler {cc} did not finish within 1 s and was stopped (ROLLERSIM_CC_TIMEOUT sets the limit): "
        "running in CasADi's VM (about 10x slower)"
    ]
    (pgid,) = _pids(tmp_path)
    assert _group_gone(pgid)  # the driver and its child, not only the driver
    assert not [p for p in fresh_compiles.rglob("*") if p.is_dir() and p.name.startswith("tmp")]


@pytest.mark.parametrize("value", ["abc", "0", "-5", "nan", "inf", ""])
def test_a_bad_compile_timeout_is_refused(monkeypatch, value):
    monkeypatch.setenv("ROLLERSIM_CC_TIMEOUT", value)
    with pytest.raises(InputError, match=f"ROLLERSIM_CC_TIMEOUT = {value!r} is not a time: .* a number > 0"):
        artefacts.cc_timeout()


def test_a_bad_compile_timeout_is_one_line_exit_2(tmp_path):
    # A fresh process on an empty cache: a kernel already compiled in this process would need no compiler.
    env = _env(ROLLERSIM_CC_TIMEOUT="ten", ROLLERSIM_CACHE=str(tmp_path / "cache"))
    proc = subprocess.run(
        [sys.executable, "-m", "rollersim.cli.app", "simulate", "--load", "synthetic", "--tmax", "1", "--out",
         str(tmp_path / "o")],
        env=env, capture_output=True, text=True, check=False, timeout=600,
    )  # fmt: skip
    rc, err = proc.returncode, proc.stderr
    assert rc == 2, err
    assert err.strip().splitlines() == [
        "rollersim: error: ROLLERSIM_CC_TIMEOUT = 'ten' is not a time: give the seconds a compile may take, "
        "a number > 0 (default 600)"
    ]
    assert not (tmp_path / "o").exists()


def test_simulate_with_a_hung_compiler_falls_back_to_the_vm_with_one_warning(tmp_path):
    cc = _hung_compiler(tmp_path)
    env = _env(CC=str(cc), ROLLERSIM_CC_TIMEOUT="2", ROLLERSIM_CACHE=str(tmp_path / "cache"))
    lines = _Lines(
        _rollersim("simulate", "--load", "synthetic", "--tmax", "10", "--out", str(tmp_path / "o"), env=env)
    )
    rc, out, err = lines.finish()
    assert rc == 0, err
    warning_lines = [ln for ln in err.splitlines() if ln.startswith("rollersim: warning:")]
    assert warning_lines == [
        f"rollersim: warning: the C compiler {cc} did not finish within 2 s and was stopped "
        "(ROLLERSIM_CC_TIMEOUT sets the limit): running in CasADi's VM (about 10x slower)"
    ]
    assert "[vm]" in out
    assert sorted(os.listdir(tmp_path / "o")) == SIMULATE_SET
    (pgid,) = _pids(tmp_path)  # one compile waited for; the others were not started
    assert _group_gone(pgid)


@pytest.mark.usefixtures("sigint_not_ignored")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_the_compile_ends_the_run_and_its_compiler(tmp_path, sig):
    cc = _hung_compiler(tmp_path)
    cache = tmp_path / "cache"
    env = _env(CC=str(cc), ROLLERSIM_CACHE=str(cache))  # the default limit, 600 s: the run waits
    lines = _Lines(
        _rollersim("simulate", "--load", "synthetic", "--tmax", "10", "--out", str(tmp_path / "o"), env=env)
    )
    lines.wait_for(lambda: _pids(tmp_path))
    rc, _, err, seconds = _signal_and_time(lines, sig)
    assert (rc, err.strip().splitlines()[-1]) == _expected(sig), err
    assert seconds < 2.0, seconds
    assert "Traceback" not in err
    (pgid,) = _pids(tmp_path)
    assert _group_gone(pgid)
    assert not (tmp_path / "o").exists()
    assert not [p for p in cache.rglob("*") if p.is_dir() and p.name.startswith("tmp")]  # the build folder


# --- signals ------------------------------------------------------------------------------------------


def _set(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())} if folder.exists() else {}


def _staging(tmp_path: Path) -> list[Path]:
    return [p for p in tmp_path.iterdir() if p.name.startswith(".o.rollersim-tmp-")]


@pytest.mark.usefixtures("sigint_not_ignored")
def test_a_signal_at_any_moment_ends_the_run_whole_or_not_at_all(tmp_path):
    """Each try completes (exit 0, the whole new set, its summary) or is interrupted (130/143, the old set).

    Never both, never a traceback, and an interrupted run ends within 2 s. The moments: the start of the
    computation (the staging folder appears), the writing of the results, the printing of the summary, its
    last line, and random ones over the run (seeded).
    """
    out = tmp_path / "o"

    def run(seed: int) -> _Lines:
        return _Lines(
            _rollersim("simulate", "--load", "synthetic", "--tmax", "30", "--seed", str(seed), "--out", str(out))
        )

    first = run(0)
    first.wait_for(lambda: _handlers_installed(first.proc.pid))
    t0 = time.monotonic()
    assert first.finish()[0] == 0
    duration = time.monotonic() - t0  # from the handlers' installation to the end of a whole run
    rng = random.Random(15)
    moments = [
        ("computing", lambda lines: _staging(tmp_path)),
        ("writing", lambda lines: any((s / "uncontrolled.nc").exists() for s in _staging(tmp_path))),
        ("summary", lambda lines: any(ln.startswith("blade ") for ln in lines.out)),
        ("last line", lambda lines: any(ln.startswith("wrote ") for ln in lines.out)),
    ]
    delays = [rng.uniform(0, duration) for _ in range(3)]
    moments += [(f"at {d:.2f} s", lambda lines, d=d: time.monotonic() - lines.t0 > d) for d in delays]
    outcomes = []
    for k, (when, moment) in enumerate(moments):
        sig = (signal.SIGTERM, signal.SIGINT)[k % 2]
        before = _set(out)
        lines = run(k + 1)
        lines.wait_for(lambda lines=lines: _handlers_installed(lines.proc.pid))
        lines.t0 = time.monotonic()
        # A random moment may come after the end of a run faster than the first: then it simply completes.
        lines.wait_for(lambda lines=lines, moment=moment: moment(lines), or_end=when.startswith("at "))
        rc, stdout, err, seconds = _signal_and_time(lines, sig)
        assert "Traceback" not in err, (when, err)
        after = _set(out)
        if rc == 0:
            assert "wrote " in stdout, when
            assert sorted(after) == SIMULATE_SET, when
            assert json.loads(after[".rollersim-output.json"])["files"] == SIMULATE_SET[1:], when
            assert after != before, when  # this run's set (another seed)
        else:
            assert (rc, err.strip().splitlines()[-1]) == _expected(sig), (when, err)
            assert "wrote " not in stdout, when
            assert after == before, when  # the previous set, byte for byte
            assert seconds < 2.0, (when, seconds)
        outcomes.append(rc == 0)
    assert outcomes[0] is False  # interrupted at the start of the computation: the series tests both outcomes
    assert outcomes[2:4] == [True, True]  # a signal once the summary prints changes nothing
    run(99).finish()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]  # what an ended run left beside it is gone


#: A command that waits inside library code: the main thread joins a thread sleeping in C, or sleeps in C
#: itself, called from code that is not rollersim's.
LIBRARY_WAIT = """
import sys, threading, time
from rollersim.cli import app

def waits(argv):
    print("waiting", flush=True)
    if sys.argv[1] == "join":
        t = threading.Thread(target=time.sleep, args=(600,), daemon=True)
        t.start()
        t.join()
    else:
        time.sleep(600)
    return 0

app._dispatch = waits
sys.exit(app.main())
"""


@pytest.mark.usefixtures("sigint_not_ignored")
@pytest.mark.parametrize("how", ["join", "sleep"])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_ends_a_wait_inside_a_library_within_2_s(tmp_path, how, sig):
    driver = tmp_path / "library_wait.py"
    driver.write_text(LIBRARY_WAIT)
    proc = subprocess.Popen(
        [sys.executable, str(driver), how], env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    lines = _Lines(proc)
    lines.wait_for(lambda: "waiting\n" in lines.out)
    rc, _, err, seconds = _signal_and_time(lines, sig)
    assert (rc, err.strip()) == _expected(sig)
    assert seconds < 2.0, seconds


#: A command that has committed its results and reports them slowly, in rollersim's own waits; then, after
#: `main`, the process lingers (in a program that embeds rollersim's command line) or ends.
LATE_SIGNAL = """
import sys, time
from pathlib import Path
from rollersim.cli import app
from rollersim.core import interrupt
from rollersim.core.outputs import OutputSet

def command(argv):
    with OutputSet(Path(sys.argv[1]), command="test") as out:
        out.path("result.txt").write_text("complete")
    print("committed", flush=True)
    interrupt.sleep(0.5)  # a wait that would end at a signal before the commit
    print("wrote result.txt", flush=True)
    return int(sys.argv[2])

app._dispatch = command
status = app.main()
print("returned", flush=True)
if sys.argv[3] == "linger":
    time.sleep(600)
sys.exit(status)
"""


@pytest.mark.usefixtures("sigint_not_ignored")
@pytest.mark.parametrize(("line", "status"), [("committed", 0), ("returned", 0), ("returned", 2)])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_after_the_commit_or_after_main_changes_nothing(tmp_path, sig, line, status):
    driver = tmp_path / "late_signal.py"
    driver.write_text(LATE_SIGNAL)
    proc = subprocess.Popen(
        [sys.executable, str(driver), str(tmp_path / "o"), str(status), "linger" if line == "returned" else "end"],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = _Lines(proc)
    lines.wait_for(lambda: f"{line}\n" in lines.out)
    rc, out, err, seconds = _signal_and_time(lines, sig)
    assert (rc, err) == (status, "")
    assert "wrote result.txt" in out
    assert (tmp_path / "o" / "result.txt").read_text() == "complete"
    assert seconds < 2.0, seconds


# --- Dask scheduler addresses -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def problem():
    blade = params.paper()
    return Problem("paper", synthetic_load(30.0, 0.01, omega0=blade.omega0, Omega=blade.Omega, seed=0))


def _grid() -> sw.Grid:
    return sw.Grid((0.02,), (45.0,), (0.9, 1.0), (0.0, 0.04))


class _Seen(http.server.BaseHTTPRequestHandler):
    """An HTTP handler that notes each connection (the server's `seen` event) before waiting for its request."""

    def setup(self) -> None:
        self.server.seen.set()
        super().setup()

    def log_message(self, format, *args) -> None:
        pass  # the probe sends no request: nothing to log


@pytest.fixture
def web_server():
    """An HTTP server on 127.0.0.1 (not a Dask scheduler): its address as tcp://, and its `seen` event."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Seen)
    server.seen = threading.Event()
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}", server.seen
    server.shutdown()
    server.server_close()


def _closed_port() -> int:
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def silent_peer():
    """A socket on 127.0.0.1 that accepts connections (the kernel's backlog) and never says a word."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield f"tcp://127.0.0.1:{s.getsockname()[1]}"


def _sweep_cli(scheduler: str, out: Path) -> list[str]:
    return ["sweep", "--mass-ratio", "0.02", "--freq-ratio", "0.9:1.0:3", "--mu", "0:0.04:3", "--tmax", "30",
            "--load", "synthetic", "--no-progress", "--out", str(out), "--scheduler", scheduler]  # fmt: skip


def test_a_web_server_is_no_scheduler_and_fails_within_10_s(problem, tmp_path, web_server):
    address, _ = web_server
    t0 = time.perf_counter()
    with pytest.raises(sw.SchedulerError, match=f"nothing at {address} greeted as a Dask scheduler does within 5 s"):
        sw.sweep(problem, _grid(), tmp_path / "s", scheduler=address, progress=False)
    assert time.perf_counter() - t0 < 10.0
    assert not list((tmp_path / "s" / "tasks").iterdir())


@pytest.mark.parametrize("peer", ["web_server", "silent_peer", "closed"])
def test_the_command_says_one_line_for_a_scheduler_that_does_not_answer(tmp_path, request, peer):
    if peer == "closed":
        address = f"tcp://127.0.0.1:{_closed_port()}"
    else:
        address = request.getfixturevalue(peer)
        address = address[0] if peer == "web_server" else address
    rc, _, err = _Lines(_rollersim(*_sweep_cli(address, tmp_path / "o"))).finish()
    assert rc == 2, err
    (line,) = err.strip().splitlines()
    why = "(Connection refused)" if peer == "closed" else "greeted as a Dask scheduler does within 5 s"
    assert line.startswith("rollersim: error: "), line
    assert address in line, line
    assert why in line, line
    assert "nothing was computed" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.usefixtures("sigint_not_ignored")
def test_a_signal_ends_the_wait_for_a_scheduler_within_2_s(tmp_path, web_server):
    address, seen = web_server
    lines = _Lines(_rollersim(*_sweep_cli(address, tmp_path / "o")))
    lines.wait_for(seen.is_set)
    rc, _, err, seconds = _signal_and_time(lines, signal.SIGINT)
    assert (rc, err.strip()) == (130, "rollersim: interrupted")
    assert seconds < 2.0, seconds


BAD_ADDRESSES = [
    "foo",
    "tcp://",
    "tcp://127.0.0.1",
    "127.0.0.1:8786",
    "tcp://127.0.0.1:99999",
    "tcp://127.0.0.1:0",
    "http://127.0.0.1:8787",
    "tls://127.0.0.1:8786",
    "inproc://127.0.0.1/1/1",
    "",
    "tcp://:8786",
]


@pytest.mark.parametrize("address", BAD_ADDRESSES)
def test_a_malformed_scheduler_address_is_refused_before_connecting(tmp_path, capsys, address):
    rc = cli.main(_sweep_cli(address, tmp_path / "o"))
    err = capsys.readouterr().err
    assert rc == 2, err
    (line,) = err.strip().splitlines()
    assert line.startswith(f"rollersim: error: --scheduler = {address!r}"), line
    assert "the expected form is tcp://HOST:PORT" in line
    assert sorted(os.listdir(tmp_path)) == []  # neither the output nor the store


def test_the_sweep_refuses_a_malformed_address_before_computing(problem, tmp_path):
    with pytest.raises(InputError, match=re.escape("scheduler = 'tcp://127.0.0.1:99999': the port 99999 is outside")):
        sw.sweep(problem, _grid(), tmp_path / "s", scheduler="tcp://127.0.0.1:99999", progress=False)
    assert not (tmp_path / "s").exists()


def test_well_formed_addresses_are_parsed():
    assert sw.parse_scheduler("tcp://127.0.0.1:8786") == ("127.0.0.1", 8786)
    assert sw.parse_scheduler("tcp://scheduler.cluster-1.example:1") == ("scheduler.cluster-1.example", 1)
    assert sw.parse_scheduler("tcp://[::1]:65535") == ("::1", 65535)


def test_a_scheduler_without_workers_fails_instead_of_waiting(problem, tmp_path, monkeypatch):
    from distributed import LocalCluster  # noqa: PLC0415  (optional extra)

    monkeypatch.setattr(sw, "WORKER_TIMEOUT_S", 1.0)
    with (
        LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster,
        pytest.raises(sw.SchedulerError, match=re.escape("has no worker (waited 1 s)")),
    ):
        sw.sweep(problem, _grid(), tmp_path / "s", scheduler=cluster.scheduler_address, progress=False)
    assert not list((tmp_path / "s" / "tasks").iterdir())


def _wait_for_scheduler(address: str) -> None:
    end = time.monotonic() + SAFETY_S
    while True:
        try:
            sw.check_scheduler(address)
            return
        except sw.SchedulerError:
            if time.monotonic() > end:
                raise
            time.sleep(0.2)


@pytest.fixture
def scheduler_process():
    """A Dask scheduler and one worker, each its own process, on 127.0.0.1: (address, scheduler process)."""
    address = f"tcp://127.0.0.1:{_closed_port()}"
    port = address.rsplit(":", 1)[1]
    run = [sys.executable, "-m"]
    sched = subprocess.Popen(
        [*run, "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"],
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = subprocess.Popen(
        [*run, "distributed.cli.dask_worker", address, "--nthreads", "1", "--no-dashboard"],
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        _wait_for_scheduler(address)
        yield address, sched
    finally:
        for proc in (worker, sched):
            proc.kill()
            proc.wait()


def test_a_scheduler_lost_mid_sweep_is_one_line_and_the_finished_tasks_stay(tmp_path, scheduler_process):
    address, sched = scheduler_process
    out = tmp_path / "o"
    argv = ["sweep", "--mass-ratio", "0.02", "--freq-ratio", "0.9:1.0:40", "--mu", "0:0.04:40", "--tmax", "200",
            "--load", "synthetic", "--no-progress", "--out", str(out), "--scheduler", address]  # fmt: skip
    lines = _Lines(_rollersim(*argv))
    tasks = tmp_path / "o.store" / "tasks"
    lines.wait_for(lambda: tasks.is_dir() and len(list(tasks.glob("[0-9]*.npz"))) >= 2)
    sched.kill()
    rc, _, err = lines.finish()
    assert rc == 2, err
    (line,) = err.strip().splitlines()  # Dask's own log lines and tracebacks included
    assert line.startswith(f"rollersim: error: the Dask cluster at {address} failed mid-sweep ("), line
    assert line.endswith("the finished tasks are in the store: run the same command again to resume"), line
    assert len(list(tasks.glob("[0-9]*.npz"))) >= 2
    assert not out.exists()
