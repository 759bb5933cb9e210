"""What the live viewer costs a real-time run: A/B, without and with it and one client (JSON).

Issue 14's requirement: the viewer with one client at full rate takes at most 10 % of a core and
does not raise the real-time misses. Each *round* runs every arm of
``scripts/barrel_launch --mode realtime --trajectory sine`` (default grouping and scheduling),
``--duration`` seconds each, in one invocation, the order alternating from round to round
(A B C, B C A, C A B, ...: rotated) so that a drift of the machine does not fall on one arm:

* **A**, without the viewer;
* **B**, with ``--viewer --viewer-port 0`` and one client (``bench/foxglove_client.py``, a
  process of its own) that connects as soon as the viewer's log shows its ``ws://`` address,
  subscribes to every advertised channel at full rate (no throttle) and reads every frame
  until the viewer closes the connection at the end of the run, counting frames and payload
  bytes per topic;
* **C**, the same with a client that subscribes only to the topics ``config/foxglove_layout.json``
  reads (the Foxglove app with the suite's layout: every per-sample stream but the bare valve
  command, and /diagnostics). The viewer reads a heavy stream from DDS only while a client
  watches it, so C is what a control engineer's view costs;
* **D**, the viewer with no client (what an unwatched ``--viewer`` costs).

Each run is measured by ``bench/suite_realtime.py``'s :func:`~suite_realtime.realtime` (the
plant's latency probe: loop latency p50/p99 and the fraction of samples whose command missed the
next tick; CPU of the five suite nodes from /proc over the steady window). That window starts
``min(1, duration/10)`` s after the plant's sample 0 and lasts ``duration - min(1,
duration/10) - 1`` s; over the same window (the same start rule, within the polling interval
of 50 ms) this script reads the CPU of the viewer process (``suite_run.node_pids`` does not list
it: it is not one of the run's nodes), of the client process (not the viewer's cost, but the
machine's: it shares the 2 cores with the run), of realtime()'s per-hop listener
(``bench/latency_hops.py``, in both arms: it subscribes to the contract's topics too) and of the
whole machine (/proc/stat, % of one core, so up to 100 × cores), the viewer's threads (its
main Python thread, Fast DDS's UDP receive threads, foxglove-sdk's tokio workers: where its
time goes) and the CPU the hypervisor gave to other machines (steal: a run with much of it was
disturbed, its misses included).

Reported per arm: viewer and client CPU [% of one core] p50 and max over rounds, suite CPU,
missed-next-tick fraction, latency p50/p99 [ms]; for B and C, the client's frames and bytes per
topic and frames per published sample; and the paired differences B − A and C − A of each round.
The verdict (``meets``, for B and for C): viewer CPU max over rounds ≤ 10 %, and the misses not
raised: the median over the rounds of its missed fraction at most :data:`MISSED_TOLERANCE` above
A's (medians, so that one
round disturbed by something else on the machine decides neither way), with the median of the
paired differences given next to it.

Usage: ``python bench/viewer_cost.py [--duration 30] [--repeats 3] [--domain N] [--out F]``
"""

from __future__ import annotations

import argparse
import json
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np
import suite_realtime  # bench/, the script's directory, is first on sys.path
from suite_run import CLK, ROOT, cpu_ticks, free_domain

from barrel_ros.core import contract

#: Issue 14's bound on the viewer's CPU with one client at full rate [% of one core].
VIEWER_CPU_LIMIT = 10.0
#: How far B's median missed fraction may lie above A's and count as not raised: 0.1 %, a
#: fifth of issue 10's target of 0.5 % [1].
MISSED_TOLERANCE = 0.001
#: The two arms: their barrel_launch options (B also gets the client).
ARMS: dict[str, list[str]] = {'A_without_viewer': [],
                              'B_with_viewer': ['--viewer', '--viewer-port', '0'],
                              'C_with_viewer_layout': ['--viewer', '--viewer-port', '0'],
                              'D_viewer_no_client': ['--viewer', '--viewer-port', '0']}
#: The arm whose viewer has no client (what an unwatched ``--viewer`` costs).
IDLE_ARM = 'D_viewer_no_client'
#: The arm whose client subscribes only to what the layout shows (as the app with it does).
LAYOUT_ARM = 'C_with_viewer_layout'
LAYOUT = ROOT / 'config' / 'foxglove_layout.json'
CLIENT = Path(__file__).with_name('foxglove_client.py')
_SERVING = re.compile(r'serving (\d+) topics on (ws://[\d.]+:\d+)')
#: Topics at one message per sample: the per-sample ones and the valve command.
FULL_RATE = tuple(t.name for t in contract.RECORDED
                  if t.per_sample or t is contract.VALVE_COMMAND)


class BenchError(RuntimeError):
    """A run could not be measured (the launch, the viewer or the client failed)."""


def machine_busy_ticks() -> int:
    """CPU time of every core but idle and iowait since boot [clock ticks] (/proc/stat)."""
    fields = [int(v) for v in Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:]]
    user, nice, system, _idle, _iowait, irq, softirq, steal = fields[:8]
    return user + nice + system + irq + softirq + steal


def steal_ticks() -> int:
    """CPU time the hypervisor gave to others since boot [clock ticks] (/proc/stat)."""
    return int(Path('/proc/stat').read_text().split('\n', 1)[0].split()[8])


def thread_ticks(pid: int) -> dict[str, int]:
    """CPU time of each thread of ``pid`` [clock ticks], summed by thread name (/proc)."""
    out: dict[str, int] = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            name = (task / 'comm').read_text().strip()
            fields = (task / 'stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        # the DDS receive threads are named per port (dds.udp.NNNN): one name for them all;
        # the main thread (the Python loop) is named after the executable
        name = ('main' if task.name == str(pid) else
                'dds.udp' if name.startswith('dds.udp') else name)
        out[name] = out.get(name, 0) + int(fields[11]) + int(fields[12])
    return out


def find_pid(*parts: str) -> int | None:
    """PID of the process whose command line contains every one of ``parts`` (None: none)."""
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
        except OSError:
            continue
        if all(p in cmd for p in parts):
            return int(entry.name)
    return None


def _wait(cond: Any, alive: threading.Thread, timeout: float, what: str) -> Any:
    """Poll ``cond()`` every 50 ms until it is truthy; its value.

    Raises:
        BenchError: If the run's thread ends first or ``timeout`` [s] passes.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = cond()
        if value:
            return value
        if not alive.is_alive():
            msg = f'the run ended before {what}'
            raise BenchError(msg)
        time.sleep(0.05)
    msg = f'{what}: not within {timeout} s'
    raise BenchError(msg)


def _serving(log: Path) -> tuple[int, str] | None:
    """``(channels, url)`` once the viewer's log has its ``serving N topics on ws://`` line."""
    m = _SERVING.search(log.read_text()) if log.is_file() else None
    return (int(m.group(1)), m.group(2)) if m else None


def _sample0(log: Path) -> bool:
    return log.is_file() and 'sample 0 at' in log.read_text()


def _start_client(url: str, channels: int, out: Path, layout: Path | None = None
                  ) -> subprocess.Popen[str]:
    """Start the client and wait until it has subscribed to every channel.

    Raises:
        BenchError: If it exits or does not subscribe within 30 s.
    """
    client = subprocess.Popen(
        [sys.executable, str(CLIENT), '--url', url, '--channels', str(channels),
         '--out', str(out), *(['--layout', str(layout)] if layout else [])],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)
    assert client.stdout is not None
    ready, _, _ = select.select([client.stdout], [], [], 30.0)
    line = client.stdout.readline() if ready else ''
    if line.strip() != 'subscribed':
        client.kill()
        _out, err = client.communicate()
        msg = f'the client did not subscribe (status {client.returncode}): {err.strip()}'
        raise BenchError(msg)
    return client


def _stop_client(client: subprocess.Popen[str]) -> None:
    """Let the client end on the viewer's close; SIGTERM it after 30 s, SIGKILL after 60 s."""
    try:
        client.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(client.pid, signal.SIGTERM)
        try:
            client.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(client.pid, signal.SIGKILL)
            client.wait()


def run_arm(duration: float, work: Path, arm: str) -> dict[str, Any]:
    """One real-time run of ``arm``, measured; in B with the viewer and its client.

    Returns:
        :func:`suite_realtime.realtime`'s measurements, and the CPU of the machine (and of the
        viewer and the client in B) over the steady window [% of one core]; in B the client's
        counts.

    Raises:
        BenchError: If the run, the viewer or the client fails.
    """
    launch_args = ARMS[arm]
    viewer = bool(launch_args)
    logs = work / 'realtime.logs'  # realtime() records to work / 'realtime'
    outcome: dict[str, Any] = {}

    def measured() -> None:
        try:
            outcome['run'] = suite_realtime.realtime(duration, work, launch_args)
        except Exception as err:  # noqa: BLE001 (raised again in the calling thread)
            outcome['error'] = err

    thread = threading.Thread(target=measured, daemon=True)
    thread.start()
    client: subprocess.Popen[str] | None = None
    client_out = work / 'client.json'
    subscribed_at = float('nan')
    try:
        if viewer:
            channels, url = _wait(lambda: _serving(logs / 'viewer.log'), thread, 120,
                                  'the viewer serving')
            if arm != IDLE_ARM:
                client = _start_client(url, channels, client_out,
                                       LAYOUT if arm == LAYOUT_ARM else None)
                subscribed_at = time.time()
        _wait(lambda: _sample0(logs / 'plant.log'), thread, 120, "the plant's sample 0")
        settle = min(1.0, duration / 10)  # realtime()'s steady window, started the same way
        time.sleep(settle)
        found = {'listener': find_pid('latency_hops.py', str(work / 'hops.json'))}
        if viewer:
            found |= {'viewer': find_pid('lib/barrel_ros/viewer ', str(logs))}
        if client is not None:
            found |= {'client': client.pid}
        missing = [n for n, p in found.items() if p is None]
        if missing:
            msg = f'{arm}: not running at the steady window: {", ".join(missing)}'
            raise BenchError(msg)
        procs = {n: p for n, p in found.items() if p is not None}
        t0, wall0 = time.monotonic(), time.time()
        c0 = {n: cpu_ticks(p) for n, p in procs.items()}
        m0, s0 = machine_busy_ticks(), steal_ticks()
        v0 = thread_ticks(procs['viewer']) if viewer else {}
        time.sleep(max(0.5, duration - settle - 1.0))
        c1 = {n: cpu_ticks(p) for n, p in procs.items()}
        m1, s1 = machine_busy_ticks(), steal_ticks()
        v1 = thread_ticks(procs['viewer']) if viewer else {}
        elapsed, wall1 = time.monotonic() - t0, time.time()
        thread.join(timeout=duration + 300)
    finally:
        if client is not None:
            _stop_client(client)
    if 'error' in outcome:
        raise BenchError(f'{arm}: {outcome["error"]}') from outcome['error']
    if 'run' not in outcome:
        raise BenchError(f'{arm}: the run did not end')
    run: dict[str, Any] = outcome['run']
    cpu = {n: round(100.0 * (c1[n] - c0[n]) / CLK / elapsed, 2) for n in c0}
    run['window'] = {'start_s': wall0, 'end_s': wall1, 'elapsed_s': round(elapsed, 3)}
    run['machine_cpu_percent_of_one_core'] = round(100.0 * (m1 - m0) / CLK / elapsed, 1)
    # CPU the hypervisor gave to other machines: a high value means the run was disturbed
    run['steal_percent_of_one_core'] = round(100.0 * (s1 - s0) / CLK / elapsed, 1)
    run['listener_cpu_percent_of_one_core'] = cpu['listener']
    if viewer:
        run['viewer_cpu_percent_of_one_core'] = cpu['viewer']
        run['viewer_threads_percent_of_one_core'] = {
            n: round(100.0 * (v1.get(n, 0) - v0.get(n, 0)) / CLK / elapsed, 2)
            for n in sorted(v1) if v1.get(n, 0) > v0.get(n, 0)}
    if client is not None:
        run['client_cpu_percent_of_one_core'] = cpu['client']
        run['client'] = _client_counts(client_out, run['samples'], wall0, wall1)
        run['client']['subscribed_before_window'] = subscribed_at < wall0
    return run


def _client_counts(path: Path, samples: int, wall0: float, wall1: float) -> dict[str, Any]:
    """The client's counts, with frames per published sample and whether it read throughout.

    Raises:
        BenchError: If the client wrote no counts.
    """
    if not path.is_file():
        raise BenchError('the client wrote no counts')
    data: dict[str, Any] = json.loads(path.read_text())
    topics: dict[str, dict[str, Any]] = data['topics']
    for name, t in topics.items():
        if name in FULL_RATE:
            t['frames_per_sample'] = round(t['frames'] / max(samples, 1), 4)
    full = [topics[n] for n in FULL_RATE if n in topics]
    data['through_window'] = bool(full) and all(
        t['first_s'] is not None and t['first_s'] <= wall0 and t['last_s'] >= wall1
        for t in full)
    data['frames_total'] = sum(t['frames'] for t in topics.values())
    data['payload_bytes_total'] = sum(t['payload_bytes'] for t in topics.values())
    data['samples'] = samples
    return data


def _metrics(run: dict[str, Any]) -> dict[str, float]:
    """The figures compared between the arms, of one run."""
    cpu = run['cpu_percent_of_one_core']
    out = {'suite_cpu_percent': float(cpu['suite']),
           'machine_cpu_percent': float(run['machine_cpu_percent_of_one_core']),
           'steal_percent': float(run['steal_percent_of_one_core']),
           'listener_cpu_percent': float(run['listener_cpu_percent_of_one_core']),
           'missed_fraction': float(run['missed_next_tick']['fraction']),
           'missed_count': float(run['missed_next_tick']['count']),
           'latency_p50_ms': float(run['latency_ms']['p50']),
           'latency_p99_ms': float(run['latency_ms']['p99'])}
    if 'viewer_cpu_percent_of_one_core' in run:
        out['viewer_cpu_percent'] = float(run['viewer_cpu_percent_of_one_core'])
        out['suite_plus_viewer_cpu_percent'] = out['suite_cpu_percent'] + out[
            'viewer_cpu_percent']
        for name in ('main', 'dds.udp', 'tokio-rt-worker'):  # Python loop, DDS receive, SDK
            out[f'viewer_thread_{name}_percent'] = float(
                run['viewer_threads_percent_of_one_core'].get(name, 0.0))
    if 'client_cpu_percent_of_one_core' in run:
        out['client_cpu_percent'] = float(run['client_cpu_percent_of_one_core'])
    return out


def _spread(values: list[float]) -> dict[str, Any]:
    a = np.asarray(values, dtype=float)
    return {'rounds': values, 'p50': float(np.median(a)), 'max': float(a.max()),
            'min': float(a.min()), 'mean': float(a.mean())}


def _clients(rounds: list[dict[str, dict[str, Any]]], arm: str) -> dict[str, Any]:
    """What the client of ``arm`` received, per topic over the rounds."""
    clients = [r[arm]['client'] for r in rounds]
    topics = sorted(clients[0]['topics'])
    per_topic = {t: {'frames': [c['topics'][t]['frames'] for c in clients],
                     'payload_bytes': [c['topics'][t]['payload_bytes'] for c in clients],
                     **({'frames_per_sample': [c['topics'][t]['frames_per_sample']
                                               for c in clients]} if t in FULL_RATE else {})}
                 for t in topics}
    return {'per_topic': per_topic, 'samples': [c['samples'] for c in clients],
            'through_window': [c['through_window'] for c in clients],
            'subscribed_before_window': [c['subscribed_before_window'] for c in clients]}


def summarize(rounds: list[dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """Per arm the spread of each figure over the rounds; the paired differences X − A."""
    per_arm: dict[str, dict[str, Any]] = {}
    metrics = {arm: [_metrics(r[arm]) for r in rounds] for arm in ARMS}
    for arm, ms in metrics.items():
        per_arm[arm] = {k: _spread([m[k] for m in ms]) for k in ms[0]}
    a = metrics['A_without_viewer']
    viewers = [arm for arm in ARMS if arm != 'A_without_viewer']
    watched = [arm for arm in viewers if arm != IDLE_ARM]
    diff = {arm: {k: _spread([mx[k] - ma[k] for ma, mx in zip(a, metrics[arm], strict=True)])
                  for k in a[0]} for arm in viewers}
    missed_a = per_arm['A_without_viewer']['missed_fraction']['p50']
    meets = {arm: {
        'viewer_cpu_max_le_10_percent':
            per_arm[arm]['viewer_cpu_percent']['max'] <= VIEWER_CPU_LIMIT,
        'misses_not_raised':
            per_arm[arm]['missed_fraction']['p50'] <= missed_a + MISSED_TOLERANCE,
    } for arm in watched}
    return {'per_arm': per_arm, 'paired_difference_minus_A': diff,
            'clients': {arm: _clients(rounds, arm) for arm in watched},
            'missed_fraction_p50': {**{arm: per_arm[arm]['missed_fraction']['p50']
                                       for arm in ARMS}, 'tolerance': MISSED_TOLERANCE},
            'meets': meets}


#: The README line above the generated :func:`cost_table` (a test checks the table under it).
COST_MARKER = '<!-- generated by bench/viewer_cost.py (cost_table): docs/bench/viewer_cost.json -->'
_COLUMNS = {'A_without_viewer': 'A: no viewer', 'B_with_viewer': 'B: every channel',
            'C_with_viewer_layout': "C: the layout's topics", 'D_viewer_no_client': 'D: no client'}


def cost_table(report: dict[str, Any]) -> str:
    """The README's table of a report: median [range] over the rounds, per arm."""
    per_arm = report['summary']['per_arm']

    def spread(arm: str, key: str, scale: float = 1.0, digits: int = 1) -> str:
        if key not in per_arm[arm]:
            return '—'
        m = per_arm[arm][key]
        lo, p50, hi = (round(m[k] * scale, digits) for k in ('min', 'p50', 'max'))
        return f'{p50} [{lo}–{hi}]'

    def threads(arm: str) -> str:
        if 'viewer_thread_main_percent' not in per_arm[arm]:
            return '—'
        return ' / '.join(f'{per_arm[arm][f"viewer_thread_{n}_percent"]["p50"]:.1f}'
                          for n in ('main', 'dds.udp', 'tokio-rt-worker'))

    arms = list(_COLUMNS)
    rows = [('viewer CPU, % of one core', [spread(a, 'viewer_cpu_percent') for a in arms]),
            ('of it: Python loop / DDS receive / foxglove-sdk', [threads(a) for a in arms]),
            ('commands that missed the next tick, %',
             [spread(a, 'missed_fraction', 100.0, 2) for a in arms]),
            ('suite CPU (the five nodes), % of one core',
             [spread(a, 'suite_cpu_percent') for a in arms])]
    lines = ['| | ' + ' | '.join(_COLUMNS.values()) + ' |', '|---' * (len(arms) + 1) + '|']
    lines += [f'| {name} | ' + ' | '.join(cells) + ' |' for name, cells in rows]
    return '\n'.join(lines)


def _commit() -> str:
    proc = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', 'HEAD'], capture_output=True,
                          text=True, check=False)
    return proc.stdout.strip()


def main(argv: list[str] | None = None) -> int:
    """Run the interleaved A/B rounds and print (or write) the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=30.0, help='each real-time run [s]')
    parser.add_argument('--repeats', type=int, default=3, help='rounds of every arm')
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID of every run (default: a free one in 150–230)')
    parser.add_argument('--out', type=Path, help='also write the JSON here')
    args = parser.parse_args(argv)
    suite_realtime.DOMAIN = args.domain if args.domain is not None else free_domain(150, 230)
    rounds: list[dict[str, dict[str, Any]]] = []
    orders: list[list[str]] = []
    with tempfile.TemporaryDirectory(prefix='barrel_viewer_cost_') as tmp:
        for r in range(args.repeats):
            order = list(ARMS)[r % len(ARMS):] + list(ARMS)[:r % len(ARMS)]  # rotated
            orders.append(order)
            results: dict[str, dict[str, Any]] = {}
            for arm in order:
                print(f'round {r + 1}: {arm}', file=sys.stderr)
                results[arm] = run_arm(args.duration, Path(tmp) / f'{arm}-{r}', arm)
            rounds.append(results)
    report = {
        'machine': {'cpus': os.cpu_count(), 'load_avg_1m_at_end': os.getloadavg()[0]},
        'commit': _commit(), 'foxglove_sdk': version('foxglove-sdk'),
        'websockets': version('websockets'), 'domain': suite_realtime.DOMAIN,
        'duration_s': args.duration, 'repeats': args.repeats,
        'arms': {arm: {'launch_args': a} for arm, a in ARMS.items()}, 'order': orders,
        'viewer_cpu_limit_percent_of_one_core': VIEWER_CPU_LIMIT,
        'summary': summarize(rounds), 'rounds': rounds,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + '\n', encoding='utf-8')
    ok = all(run['exit_status'] == 0 for res in rounds for run in res.values())
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
