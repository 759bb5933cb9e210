"""Soak the node suite in real time: every node's memory over time, and the loop minute by minute.

Runs ``scripts/barrel_launch --mode realtime --trajectory sine --duration SECONDS`` (the five
processes, a sine as long as the run) on a free ROS domain in 150–230, and meanwhile

* samples every node's resident set size (``VmRSS``) every ``--sample-period`` seconds and its
  CPU time; reported per node: RSS at the start (after ``--warmup`` seconds) and at the end, the
  least-squares slope over the samples after the warm-up [kB/s and MB/h, 1 kB = 1000 bytes]
  (also over each half of that window: a growth that settles is steeper in the first), and CPU
  [% of one core] over the same window;
* listens to ``/diagnostics`` (about 1 Hz per node) for the plant's counters: missed ticks
  (ticks at which no command had arrived), late ticks (skipped, more than a period late) and
  commands received, per minute;
* with the plant's latency probe (``latency_log``, on unless ``--no-probe``; see
  ``bench/suite_run.py``), loop latency per minute (sample k published → command k received
  by the plant: p50/p99/max) and commands that missed the next tick.

**The probe costs the plant memory.** It keeps every matched latency (a tuple of three ints)
and every tick time in lists until the plant stops: about 240 bytes per sample, 120 kB/s,
several times a leak of a few tens of bytes per slice. The plant's slope is therefore also given
with the probe's own growth subtracted (``probe_corrected``, an estimate from the object sizes);
for an exact figure of the plant's memory run with ``--no-probe`` (the other nodes are unaffected
either way).

Usage: ``python bench/soak.py --duration SECONDS --out FILE.json [--rt-priority N]
[--warmup 30] [--sample-period 5] [--no-probe] [--keep DIR]``
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from suite_run import (  # bench/, the script's directory, is first on sys.path
    CLK,
    NODES,
    ROOT,
    TS,
    LatencyLog,
    cpu_ticks,
    free_domain,
    launch_realtime,
    node_pids,
    probe_params,
    read_latency_log,
    rss_kib,
    stats_ms,
    wait_start,
)

#: Soak runs keep off 10–100, the range the tests and barrel_launch pick from (a free domain in
#: this range, found by the suite's ``free_domain``, and locked by barrel_launch).
DOMAINS = (150, 230)
#: The issue-9 target: no node's RSS grows more than this [MB per hour].
TARGET_MB_PER_H = 2.0
#: pymalloc hands out blocks in multiples of this [bytes] (CPython 3.11, 64-bit).
_PYMALLOC_ALIGN = 16
_LIST_SLOT = 8


@dataclasses.dataclass
class Series:
    """RSS and CPU samples of the run's nodes.

    Attributes:
        t: Sample times [s since the plant's sample 0].
        rss: RSS per node [KiB] per sample (None when the process was gone).
        cpu: CPU time per node [clock ticks] per sample.
    """

    t: list[float] = dataclasses.field(default_factory=list)
    rss: dict[str, list[int | None]] = dataclasses.field(default_factory=dict)
    cpu: dict[str, list[int | None]] = dataclasses.field(default_factory=dict)

    def sample(self, t: float, pids: dict[str, int]) -> None:
        """Read every node's RSS and CPU time now."""
        self.t.append(t)
        for name, pid in pids.items():
            self.rss.setdefault(name, []).append(rss_kib(pid))
            try:
                ticks: int | None = cpu_ticks(pid)
            except OSError:
                ticks = None
            self.cpu.setdefault(name, []).append(ticks)


@dataclasses.dataclass
class PlantStatus:
    """The plant's /diagnostics counters as received.

    Attributes:
        t: Arrival [s since the plant's sample 0].
        values: The status values that are integers (``missed_ticks``, ``late_ticks``,
            ``commands``, ``sample``, ...).
    """

    t: float
    values: dict[str, int]


class DiagnosticsListener:
    """A ``/diagnostics`` subscriber in this process, on the run's domain: the plant's counters."""

    def __init__(self) -> None:
        import rclpy  # noqa: PLC0415
        from diagnostic_msgs.msg import DiagnosticArray  # noqa: PLC0415
        from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415

        from barrel_ros.core import contract  # noqa: PLC0415
        from barrel_ros.nodes.conversions import qos_profile  # noqa: PLC0415

        self.t0: float | None = None
        self.plant: list[PlantStatus] = []
        self.levels: dict[str, int] = {}
        rclpy.init(args=[])
        self._node: Any = rclpy.create_node(f'soak_listener_{os.getpid()}')
        self._sub = self._node.create_subscription(
            DiagnosticArray, contract.DIAGNOSTICS.name, self._on_status,
            qos_profile(contract.DIAGNOSTICS.qos))
        self._executor: Any = SingleThreadedExecutor()
        self._executor.add_node(self._node)

    def _on_status(self, msg: Any) -> None:
        now = time.monotonic()
        for status in msg.status:
            name = str(status.name).removeprefix('barrel_ros/')
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            self.levels[name] = max(self.levels.get(name, 0), level)
            if name != 'plant' or self.t0 is None:
                continue
            values = {}
            for kv in status.values:
                with contextlib.suppress(ValueError):
                    values[str(kv.key)] = int(kv.value)
            self.plant.append(PlantStatus(now - self.t0, values))

    def spin_until(self, when: float) -> None:
        """Take the status messages that arrive until ``time.monotonic()`` reaches ``when``."""
        while (left := when - time.monotonic()) > 0:
            self._executor.spin_once(timeout_sec=min(left, 0.1))

    def close(self) -> None:
        """Leave the domain."""
        from rclpy.utilities import try_shutdown  # noqa: PLC0415

        self._executor.shutdown(timeout_sec=1.0)
        self._node.destroy_node()
        try_shutdown()


def slope(t: npt.NDArray[np.float64], y: npt.NDArray[np.float64]) -> float | None:
    """Least-squares slope of ``y`` over ``t`` (None with fewer than three points)."""
    if t.size < 3 or float(np.ptp(t)) <= 0.0:
        return None
    return float(np.polyfit(t, y, 1)[0])


def node_memory(series: Series, warmup: float, end: float) -> dict[str, Any]:
    """Per node: RSS at the start (after ``warmup``) and the end, slope, CPU over that window.

    Samples after ``end`` (the run's last sample; the nodes then stop) are left out.
    """
    t_all = np.asarray(series.t, dtype=np.float64)
    out: dict[str, Any] = {}
    for name in NODES:
        rss = series.rss.get(name)
        if rss is None:
            continue
        ok = np.array([v is not None for v in rss]) & (t_all >= warmup) & (t_all <= end)
        t = t_all[ok]
        kib = np.array([v for v, keep in zip(rss, ok, strict=True) if keep], dtype=np.float64)
        bytes_ = kib * 1024.0
        rate = slope(t, bytes_)
        half = t.size // 2
        first, second = slope(t[:half + 1], bytes_[:half + 1]), slope(t[half:], bytes_[half:])
        cpu = [c for c, keep in zip(series.cpu[name], ok, strict=True) if keep and c is not None]
        span = float(t[-1] - t[0]) if t.size > 1 else 0.0
        out[name] = {
            'samples': int(t.size),
            'window_s': [float(t[0]), float(t[-1])] if t.size else None,
            'rss_kib_start': int(kib[0]) if kib.size else None,
            'rss_kib_end': int(kib[-1]) if kib.size else None,
            'rss_kib_max': int(kib.max()) if kib.size else None,
            'slope_kb_per_s': rate / 1e3 if rate is not None else None,
            'slope_mb_per_h': rate * 3600.0 / 1e6 if rate is not None else None,
            # a growth that settles (caches, pools filling) is steeper in the first half
            'slope_halves_kb_per_s': [r / 1e3 if r is not None else None
                                      for r in (first, second)],
            'end_minus_start_kib': int(kib[-1] - kib[0]) if kib.size else None,
            'cpu_percent_of_one_core': 100.0 * (cpu[-1] - cpu[0]) / CLK / span
            if len(cpu) > 1 and span > 0 else None,
        }
        if rate is not None:
            out[name]['meets_target'] = rate * 3600.0 / 1e6 <= TARGET_MB_PER_H
    return out


def _block(size: int) -> int:
    return -(-size // _PYMALLOC_ALIGN) * _PYMALLOC_ALIGN


def probe_growth(log: LatencyLog, window_ns: tuple[int, int],
                 tick_window_ns: tuple[int, int]) -> dict[str, float]:
    """What the plant's probe itself kept in a window [bytes/s], from its entries' sizes.

    A latency entry is a 3-tuple of ints (sample index, two system-clock stamps) in a list; a
    tick is one steady-clock int in a list. Sizes are those of this interpreter's objects of the
    same magnitudes, rounded up to pymalloc's blocks.
    """
    k_typical = int(log.lat[-1, 0]) if log.lat.size else 100_000
    stamp = int(log.lat[-1, 1]) if log.lat.size else time.time_ns()
    tick = int(log.tick_ns[-1]) if log.tick_ns.size else time.monotonic_ns()
    per_latency = (_block(sys.getsizeof((0, 0, 0))) + _block(sys.getsizeof(k_typical))
                   + 2 * _block(sys.getsizeof(stamp)) + _LIST_SLOT)
    per_tick = _block(sys.getsizeof(tick)) + _LIST_SLOT
    lo, hi = window_ns
    n_lat = int(np.count_nonzero((log.lat[:, 1] >= lo) & (log.lat[:, 1] <= hi)))
    tlo, thi = tick_window_ns
    n_ticks = int(np.count_nonzero((log.tick_ns >= tlo) & (log.tick_ns <= thi)))
    seconds = (hi - lo) * 1e-9
    return {'bytes_per_latency_entry': per_latency, 'bytes_per_tick': per_tick,
            'latency_entries': n_lat, 'ticks': n_ticks,
            'bytes_per_s': (n_lat * per_latency + n_ticks * per_tick) / seconds
            if seconds > 0 else float('nan')}


def per_minute(statuses: list[PlantStatus], log: LatencyLog | None,
               duration: float) -> list[dict[str, Any]]:
    """The loop minute by minute.

    A minute is 30 000 samples (minute m holds samples k in [30000·m, 30000·(m+1)); ticks
    skipped late make it a little longer in wall time). Counters (missed ticks, late ticks,
    commands received) are the differences of the plant's /diagnostics values between the last
    status of each minute and of the one before, placed by the status's ``sample`` value. With
    the probe: loop latency per sample, and the samples whose command came later than one period
    after them, or never.
    """
    per_min_samples = round(60.0 / TS)
    minutes = max(1, int(np.ceil(duration / 60.0)))
    rows: list[dict[str, Any]] = [{'minute': m} for m in range(minutes)]
    keys = {'missed_ticks': 'missed_ticks', 'late_ticks': 'late_ticks',
            'commands': 'commands_received'}
    prev = dict.fromkeys(keys, 0)
    for m, row in enumerate(rows):
        inside = [s for s in statuses
                  if 'sample' in s.values and s.values['sample'] < (m + 1) * per_min_samples]
        last = inside[-1].values if inside else {}
        for key, label in keys.items():
            value = last.get(key)
            row[label] = None if value is None else value - prev[key]
            if value is not None:
                prev[key] = value
    if log is None or not log.lat.size:
        return rows
    minute_of = log.lat[:, 0] // per_min_samples
    lat_ms = log.latency_ms
    for m, row in enumerate(rows):
        sel = minute_of == m
        here = lat_ms[sel]
        k_lo, k_hi = m * per_min_samples, min((m + 1) * per_min_samples, log.samples)
        expected = max(0, k_hi - k_lo)
        on_time = int(np.count_nonzero(here <= TS * 1e3))
        row['samples'] = int(np.count_nonzero(sel))
        row['latency_ms'] = stats_ms(here)
        row['commands_missed_next_tick'] = max(0, expected - on_time) if expected else None
    return rows


@contextlib.contextmanager
def _workdir(keep: Path | None) -> Iterator[Path]:
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
        yield keep
        return
    tmp = Path(tempfile.mkdtemp(prefix='barrel_soak_'))
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def soak(duration: float, warmup: float, period: float, launch_args: list[str], probe: bool,
         work: Path) -> dict[str, Any]:
    """Run the suite for ``duration`` seconds and measure it (see the module docstring)."""
    domain = free_domain(*DOMAINS)
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    listener = DiagnosticsListener()
    bag = work / 'soak'
    logs = Path(f'{bag}.logs')
    params, lat_file = probe_params(work) if probe else (None, None)
    proc = launch_realtime(bag, duration, launch_args, params, domain)
    series = Series()
    try:
        wait_start(proc, logs / 'plant.log', 180)
        t0 = time.monotonic()
        listener.t0 = t0
        pids = node_pids(logs)
        missing = [n for n in NODES if n not in pids]
        nxt = t0
        while proc.poll() is None:
            now = time.monotonic()
            if now >= nxt:
                series.sample(now - t0, pids)
                nxt += period
            listener.spin_until(min(nxt, time.monotonic() + 0.5))
        rc = proc.wait()
    finally:
        if proc.poll() is None:  # interrupted: stop the run through its process group
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(timeout=60)
        listener.close()
    memory = node_memory(series, warmup, duration)
    log = read_latency_log(lat_file) if lat_file is not None and lat_file.is_file() else None
    result: dict[str, Any] = {
        'exit_status': rc, 'domain': domain, 'nodes_not_found': missing,
        'worst_diagnostic_level': listener.levels,
        'nodes': memory,
        'per_minute': per_minute(listener.plant, log, duration),
        'rss_series': {'t_s': [round(t, 2) for t in series.t], **series.rss},
    }
    last = listener.plant[-1].values if listener.plant else {}
    result['totals'] = {'missed_ticks': last.get('missed_ticks'),
                        'late_ticks': last.get('late_ticks'),
                        'commands_received': last.get('commands'),
                        'samples': last.get('sample')}
    if log is not None:
        result['totals'].update({
            'probe_samples': log.samples, 'probe_missed_ticks': log.missed_ticks,
            'probe_late_ticks': log.late_ticks,
            'commands_missed_next_tick': log.missed_next_tick(),
            'latency_ms': stats_ms(log.latency_ms)})
        plant = memory.get('plant', {})
        window = plant.get('window_s')
        if window and log.lat.size and log.tick_ns.size:
            pub0 = int(log.lat[:, 1].min())
            tick0 = int(log.tick_ns.min())
            w = (pub0 + int(window[0] * 1e9), pub0 + int(window[1] * 1e9))
            tw = (tick0 + int(window[0] * 1e9), tick0 + int(window[1] * 1e9))
            growth = probe_growth(log, w, tw)
            corrected = None
            if plant.get('slope_kb_per_s') is not None:
                corrected = plant['slope_kb_per_s'] * 1e3 - growth['bytes_per_s']
            plant['probe'] = {
                **growth,
                'note': "the latency probe's own lists, estimated; run --no-probe for the "
                        "plant's exact figure",
                'probe_corrected_slope_kb_per_s':
                    corrected / 1e3 if corrected is not None else None,
                'probe_corrected_slope_mb_per_h':
                    corrected * 3600.0 / 1e6 if corrected is not None else None,
                'probe_corrected_meets_target':
                    corrected * 3600.0 / 1e6 <= TARGET_MB_PER_H if corrected is not None
                    else None}
    return result


def code_version() -> dict[str, Any]:
    """The checkout: commit, files changed since, and installed files that differ from it."""
    def git(*args: str) -> str:
        try:
            return subprocess.run(['git', '-C', str(ROOT), *args], capture_output=True,
                                  text=True, check=False, timeout=10).stdout
        except (OSError, subprocess.SubprocessError):
            return ''

    changed = [line[3:] for line in git('status', '--porcelain').splitlines() if line[3:]]
    import barrel_ros  # noqa: PLC0415 - the installed package the nodes run from

    installed = Path(barrel_ros.__file__).parent
    differ = sorted(str(f.relative_to(installed.parent)) for f in installed.rglob('*.py')
                    if not (ROOT / f.relative_to(installed.parent)).is_file()
                    or (ROOT / f.relative_to(installed.parent)).read_bytes() != f.read_bytes())
    return {'commit': git('rev-parse', 'HEAD').strip(), 'changed_files': changed,
            'installed_package': str(installed), 'installed_files_differing': differ}


def meets_target(nodes: dict[str, Any]) -> bool:
    """Whether every node's RSS slope is within :data:`TARGET_MB_PER_H`.

    The plant's counts with the probe's own growth subtracted when the probe ran.
    """
    for figures in nodes.values():
        probe = figures.get('probe', {})
        ok = probe.get('probe_corrected_meets_target', figures.get('meets_target'))
        if not ok:
            return False
    return bool(nodes)


def main(argv: list[str] | None = None) -> int:
    """Run the soak and print (or write) the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, required=True,
                        help='run length [s] (the sine runs this long)')
    parser.add_argument('--out', type=Path, help='also write the JSON here')
    parser.add_argument('--rt-priority', type=int, default=0,
                        help='SCHED_FIFO priority for plant, observer, controller '
                             '(barrel_launch --rt-priority; 0 = normal scheduling)')
    parser.add_argument('--warmup', type=float, default=30.0,
                        help='seconds after sample 0 left out of the memory figures')
    parser.add_argument('--sample-period', type=float, default=5.0,
                        help='RSS sampling period [s]')
    parser.add_argument('--no-probe', dest='probe', action='store_false',
                        help="no plant latency probe (exact plant memory; no latency figures)")
    parser.add_argument('--keep', type=Path,
                        help='keep the bag and logs in this directory (default: deleted)')
    args = parser.parse_args(argv)
    if args.duration <= args.warmup + 3 * args.sample_period:
        parser.error('--duration must exceed --warmup by at least three sample periods')
    launch_args = ['--rt-priority', str(args.rt_priority)] if args.rt_priority else []
    with _workdir(args.keep) as work:
        run = soak(args.duration, args.warmup, args.sample_period, launch_args, args.probe, work)
    report = {
        'machine': {'cpus': os.cpu_count(), 'load_avg_1m_at_end': os.getloadavg()[0]},
        'code': code_version(),
        'settings': {'duration_s': args.duration, 'warmup_s': args.warmup,
                     'sample_period_s': args.sample_period, 'trajectory': 'sine',
                     'probe': args.probe,
                     'scheduling': f'SCHED_FIFO {args.rt_priority} for plant, observer, '
                                   'controller' if args.rt_priority
                     else 'normal (SCHED_OTHER); recorder at nice 10'},
        'target_mb_per_h': TARGET_MB_PER_H,
        'meets_target': meets_target(run['nodes']),
        **run,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + '\n', encoding='utf-8')
    return 0 if run['exit_status'] == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
