"""What the suite benchmarks share: start a real-time run, find its nodes, read the plant's probe.

Used by ``bench/suite_realtime.py`` and ``bench/soak.py``. A run is ``scripts/barrel_launch
--mode realtime``, isolated on localhost, on a free domain the launch script picks and locks (or
on one given, see :func:`free_domain`). The plant's latency probe
(``latency_log``) stamps each sample's publication and each valve command's arrival and matches
them through ``/barrel/controller/state``; it writes its log when the plant shuts down.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'scripts' / 'barrel_launch'
NODES = ('plant', 'trajectory', 'observer', 'controller', 'recorder')
TS = 0.002
CLK = os.sysconf('SC_CLK_TCK')


def installed_prefix() -> Path:
    """The ament prefix of the installed suite, as barrel_launch finds it (else ``.venv``)."""
    from ament_index_python.packages import (  # noqa: PLC0415
        PackageNotFoundError,
        get_package_prefix,
    )

    try:
        return Path(get_package_prefix('barrel_ros'))
    except (PackageNotFoundError, OSError):  # not found, or no AMENT_PREFIX_PATH
        return ROOT / '.venv'


def free_domain(low: int, high: int) -> int:
    """A ROS domain id in ``[low, high]`` on which no node is seen (the suite's ``free_domain``).

    Raises:
        RuntimeError: If ``free_domain`` finds none.
    """
    env = suite_env(random.randint(low, high))
    proc = subprocess.run([str(installed_prefix() / 'lib' / 'barrel_ros' / 'free_domain'),
                           '--candidates', f'{low}-{high}', '--listen', '0.5'], env=env,
                          capture_output=True, text=True, timeout=120, check=False)
    if proc.returncode != 0:
        msg = f'free_domain found no free domain in {low}-{high}: {proc.stderr.strip()}'
        raise RuntimeError(msg)
    return int(proc.stdout.split()[-1])


def suite_env(domain: int) -> dict[str, str]:
    """This process's environment with ``domain`` and discovery on localhost only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def node_pids(logs: Path) -> dict[str, int]:
    """PIDs of the suite's processes of the run whose logs are in ``logs``.

    A process of one node is keyed by the node's name; a ``group`` process by its members
    joined with ``+`` (``observer+controller``), as barrel_launch labels it.
    """
    pids: dict[str, int] = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = [c.decode(errors='replace')
                   for c in (entry / 'cmdline').read_bytes().split(b'\0')]
        except OSError:
            continue
        text = ' '.join(cmd)
        if str(logs) not in text:
            continue
        exe = next((i for i, c in enumerate(cmd) if c.endswith('/lib/barrel_ros/group')), None)
        if exe is not None:
            members = cmd[exe + 1:cmd.index('--ros-args')] if '--ros-args' in cmd else []
            pids['+'.join(dict.fromkeys(m for m in members if m in NODES))] = int(entry.name)
            continue
        for name in NODES:
            if f'lib/barrel_ros/{name} ' in text:
                pids[name] = int(entry.name)
    return pids


def cpu_ticks(pid: int) -> int:
    """User + system CPU time of ``pid`` [clock ticks, :data:`CLK` per second]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime, stime


def rss_kib(pid: int) -> int | None:
    """Resident set size of ``pid`` [KiB] (``VmRSS``), or None if it is gone."""
    try:
        text = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    return None


def wait_start(proc: subprocess.Popen[bytes], log: Path, timeout: float) -> None:
    """Wait until the plant logged its sample 0.

    Raises:
        RuntimeError: If the launch script exits first or the timeout passes.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            msg = f'barrel_launch exited early with status {proc.returncode}'
            raise RuntimeError(msg)
        if log.is_file() and 'sample 0 at' in log.read_text():
            return
        time.sleep(0.05)
    raise RuntimeError('the plant did not start within the timeout')


def pct(x: npt.NDArray[np.floating[Any]], q: float) -> float:
    """The ``q``-th percentile of ``x`` (NaN if empty)."""
    return float(np.percentile(x, q)) if x.size else float('nan')


def stats_ms(x: npt.NDArray[np.floating[Any]]) -> dict[str, float]:
    """p50, p99 and max of ``x`` (NaN if empty)."""
    return {'p50': pct(x, 50), 'p99': pct(x, 99),
            'max': float(x.max()) if x.size else float('nan')}


def probe_params(work: Path) -> tuple[Path, Path]:
    """Write the parameter file that turns the plant's latency probe on.

    Returns:
        The parameter file and the path the plant will write its log to.
    """
    lat_file = work / 'latency.json'
    params = work / 'bench.yaml'
    params.write_text(f"plant:\n  ros__parameters:\n    latency_log: '{lat_file}'\n",
                      encoding='utf-8')
    return params, lat_file


def launch_realtime(bag: Path, duration: float, launch_args: list[str],
                    params: Path | None = None,
                    domain: int | None = None) -> subprocess.Popen[bytes]:
    """Start ``barrel_launch`` in real time (sine trajectory) in its own session.

    Its own output goes to ``<bag>.launch.out`` (:func:`launch_tail`).

    Args:
        bag: Bag to record (its logs go to ``<bag>.logs``).
        duration: Run length [s].
        launch_args: Further ``barrel_launch`` options.
        params: Extra parameter file (``--params-file``).
        domain: ``--domain`` (None: barrel_launch picks a free one in 10–100).
    """
    extra = ['--params-file', str(params)] if params is not None else []
    if domain is not None:
        extra += ['--domain', str(domain)]
    env = dict(os.environ) if domain is None else suite_env(domain)
    with Path(f'{bag}.launch.out').open('wb') as out:
        return subprocess.Popen(
            ['bash', str(LAUNCH), '--mode', 'realtime', '--trajectory', 'sine', '--duration',
             str(duration), '--bag', str(bag), *extra, '--no-summary', *launch_args],
            env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)


def launch_tail(bag: Path, lines: int = 8) -> list[str]:
    """The last ``lines`` lines ``barrel_launch`` printed for ``bag``: why a run failed."""
    path = Path(f'{bag}.launch.out')
    text = path.read_text(encoding='utf-8', errors='replace') if path.is_file() else ''
    return text.splitlines()[-lines:]


@dataclasses.dataclass(frozen=True)
class LatencyLog:
    """The plant's latency probe log.

    Attributes:
        lat: One row per matched command: sample k, its publication and the command's arrival
            [ns, system clock].
        tick_ns: The time of every tick [ns, steady clock].
        samples: Samples published.
        ticks: Ticks run.
        missed_ticks: Ticks at which no command had arrived since the previous one.
        late_ticks: Ticks that came more than a period late (each integrated the periods
            that elapsed and published only the last: the others are dropped samples).
        commands: Commands received.
    """

    lat: npt.NDArray[np.int64]
    tick_ns: npt.NDArray[np.int64]
    samples: int
    ticks: int
    missed_ticks: int
    late_ticks: int
    commands: int

    @property
    def latency_ms(self) -> npt.NDArray[np.float64]:
        """Loop latency of each matched command [ms]: sample published → command received."""
        return np.asarray(self.lat[:, 2] - self.lat[:, 1], dtype=np.float64) * 1e-6

    def missed_next_tick(self) -> int:
        """Samples whose command came later than one period after them, or never."""
        late = int(np.count_nonzero(self.latency_ms > TS * 1e3))
        return late + self.samples - int(self.lat.shape[0])


def read_latency_log(path: Path) -> LatencyLog:
    """Load the plant's latency probe log."""
    data = json.loads(path.read_text())
    return LatencyLog(
        lat=np.array(data['latencies'], dtype=np.int64).reshape(-1, 3),
        tick_ns=np.array(data['tick_ns'], dtype=np.int64),
        samples=int(data['samples']), ticks=int(data.get('ticks', 0)),
        missed_ticks=int(data['missed_ticks']), late_ticks=int(data.get('late_ticks', 0)),
        commands=int(data.get('commands', 0)))


class BusyLoops:
    """``n`` busy-loop processes at normal priority while a run lasts: a loaded machine.

    What a CI worker running other tests beside the suite is. Each is its own session, ended
    by its process group on exit.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.procs: list[subprocess.Popen[bytes]] = []

    def __enter__(self) -> BusyLoops:
        for _ in range(self.n):
            self.procs.append(subprocess.Popen(
                [sys.executable, '-c', 'while True: pass'], stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL, start_new_session=True))
        return self

    def __exit__(self, *exc: object) -> None:
        for proc in self.procs:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        self.procs.clear()


def final_status(bag: Path, name: str) -> dict[str, str]:
    """The key-values of the last status named ``name`` recorded on /diagnostics in ``bag``."""
    from barrel_ros.bag.reader import read_statuses  # noqa: PLC0415

    last = [s.values for s in read_statuses(bag) if s.name == name]
    return last[-1] if last else {}
