"""Fixtures for the node tests: real executables, real processes, real DDS.

Every test gets its own random ROS_DOMAIN_ID in 101–149 (:data:`TEST_DOMAINS`: never one that
``barrel_launch`` picks by itself, 10–100, nor the soak benchmark's, 150–230, so a launch of
another run on this machine cannot land on a test's domain) and ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST; every process it starts runs in its own process group (session), and only those
groups are signalled and reaped at teardown.
"""

from __future__ import annotations

import contextlib
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ROOT / 'scripts' / 'barrel_launch'
STANDIN = Path(__file__).with_name('rig_standin.py')
#: The domains a test's own processes use (inclusive): outside barrel_launch's free-domain
#: range (10–100) and the soak benchmark's (150–230).
TEST_DOMAINS = (101, 149)

# A test run started in the background of a non-interactive shell inherits SIGINT ignored, and
# an ignored signal stays ignored across exec: the launch script (bash cannot trap a signal
# ignored at its start) would then never stop on the SIGINT the tests send it. Give this
# process Python's own SIGINT handler back; the processes it starts get the default one.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def exe(name: str) -> Path:
    """``<prefix>/lib/barrel_ros/<name>``, resolved through the ament index as ros2 run does."""
    return Path(get_package_prefix('barrel_ros')) / 'lib' / 'barrel_ros' / name


class Processes:
    """Processes started by one test, each in its own session; cleaned up at teardown."""

    def __init__(self, env: dict[str, str], tmp: Path) -> None:
        self.env = env
        self.tmp = tmp
        self.procs: list[subprocess.Popen[str]] = []

    def start(self, argv: list[str], log: str) -> subprocess.Popen[str]:
        out = (self.tmp / f'{log}.out').open('w')
        proc = subprocess.Popen(argv, env=self.env, stdout=out, stderr=subprocess.STDOUT,
                                text=True, start_new_session=True, cwd=self.tmp)
        self.procs.append(proc)
        return proc

    def node(self, name: str, *params: str, log: str | None = None) -> subprocess.Popen[str]:
        argv = [str(exe(name)), '--ros-args', '-r', f'__node:={name}']
        for p in params:
            argv += ['-p', p]
        return self.start(argv, log or name)

    def output(self, log: str) -> str:
        return (self.tmp / f'{log}.out').read_text()

    @staticmethod
    def stop(proc: subprocess.Popen[str], sig: int = signal.SIGINT,
             timeout: float = 30.0) -> int:
        if proc.poll() is None:
            os.killpg(proc.pid, sig)
        return proc.wait(timeout=timeout)

    def cleanup(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                    proc.wait(timeout=15)
                except (subprocess.TimeoutExpired, ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait(timeout=5)
            # the group itself (children of the launch script live in their own)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)


@pytest.fixture
def ros_env() -> dict[str, str]:
    """The environment of one test: its own domain, localhost discovery."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(random.randint(*TEST_DOMAINS))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def procs(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Processes]:
    p = Processes(ros_env, tmp_path)
    yield p
    p.cleanup()


def launch(procs: Processes, *args: str, log: str = 'launch',
           free_domain: bool = False) -> subprocess.Popen[str]:
    """Start scripts/barrel_launch with ``args`` in its own session.

    On the test's own domain unless ``args`` name one, or ``free_domain``: then no domain is
    given and the launch picks a free one as a user's does (its probe watches each candidate
    for 1 s, so a test pays that only where the domain choice is what it tests).
    """
    if '--domain' not in args and not free_domain:
        args = ('--domain', procs.env['ROS_DOMAIN_ID'], *args)
    return procs.start(['bash', str(LAUNCH), *args], log)


def run_launch(procs: Processes, *args: str, timeout: float = 120.0,
               free_domain: bool = False) -> tuple[int, str]:
    """Run scripts/barrel_launch to the end; return (exit status, output)."""
    proc = launch(procs, *args, free_domain=free_domain)
    rc = proc.wait(timeout=timeout)
    return rc, procs.output('launch')


def assert_ended_at_startup(rc: int, out: str, line: str) -> None:
    """A launch a node's configuration error ended: exit 2, that one line, every process
    stopped by its first SIGINT (one still in its imports too: a lost SIGINT cost 20 s and a
    SIGTERM), and no tracking summary of a run that never ran."""
    assert rc == 2, out
    assert line in out, out
    assert 'did not stop on SIGINT' not in out, out
    assert 'analyze:' not in out, out
    assert 'metrics:' not in out, out
    assert 'Traceback' not in out, out


def processes_mentioning(text: str) -> list[int]:
    """PIDs of live processes whose command line contains ``text``."""
    found = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmd = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
        except OSError:
            continue
        if text in cmd:
            found.append(int(entry.name))
    return found


def wait_for(condition: object, timeout: float, what: str) -> None:
    """Poll ``condition()`` until true; fail naming ``what`` after ``timeout`` s (a guard
    against hangs, not a timing assertion)."""
    assert callable(condition)
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out after {timeout} s waiting for {what}')
        time.sleep(0.05)


def wait_for_the_run(proc: subprocess.Popen[str], logs: Path, timeout: float = 90) -> None:
    """Wait until the plant logged its sample 0 (the run began), or the launch ended (its
    exit status is then the test's to check)."""
    plant = logs / 'plant.log'
    wait_for(lambda: proc.poll() is not None or (
        plant.is_file() and 'sample 0' in plant.read_text()), timeout, 'the plant to start the run')


PYTHON = sys.executable


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every node test goes to one xdist worker (``scripts/test`` runs ``-n 2 --dist loadgroup``).

    The node tests run real-time suites: one at a time they are the machine's only real-time
    load (and draw their domains from one range without racing each other), while the other
    worker runs the core, bag and CLI tests, which start no ROS process.
    """
    here = Path(__file__).parent
    for item in items:
        if here in item.path.parents:
            item.add_marker(pytest.mark.xdist_group('ros_nodes'))
