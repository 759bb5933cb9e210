"""Fail-safe after a lost observer: time from its SIGKILL to the rig's 0 V, per DDS transport.

A HIL run as ``test/nodes/test_fail_safe.py`` does it (``barrel_launch --hil --group none``
against the stand-in rig, ``test/nodes/rig_standin.py``, which stamps every command's arrival
on the system-wide monotonic clock), the observer killed outright, the controller's stale rule
(``safety.stale_periods`` = 25 periods, 50 ms) the only thing that stops the valve: the launch
script, which would stop the controller on seeing the observer gone, is held (SIGSTOP) for
``--hold`` seconds from the kill. Each trial reports the time to the first 0 V at the rig.

Kill modes:

* ``random``: once the rig has received 300 non-zero commands (as the test does).
* ``in-send``: the moment the observer is inside a send (gdb, attached before the rig starts:
  a breakpoint, the process stopped there and killed). With shared memory, at the ``call
  interprocess_mutex::lock`` of ``SharedMemManager::Port::try_push`` for a port of the
  recorder's (which the controller's command and status go to), stepped over so the observer
  dies holding the port's lock: the case a random kill hits now and then. With UDP, at the
  entry of ``UDPTransportInterface::send``. The breakpoint addresses come from the library's
  symbols (``nm``, ``objdump``); gdb and binutils must be installed.

Transports: ``udp`` (the suite's, ``--dds-transport udp``) and ``shm`` (the middleware default,
shared memory and UDP). The configurations run interleaved, ``--trials`` rounds.

usage: python bench/fail_safe_stall.py --domain N [--trials 3] [--transports udp shm]
       [--kills random in-send] [--hold 5] [--out FILE]   (the suite installed, env.sh sourced)
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from suite_run import LAUNCH, ROOT, node_pids, suite_env

STANDIN = ROOT / 'test' / 'nodes' / 'rig_standin.py'
#: ``SharedMemManager::Port::try_push`` and ``UDPTransportInterface::send(..., Locator_t, ...)``.
TRY_PUSH = ('_ZN8eprosima7fastdds4rtps16SharedMemManager4Port8try_push'
            'ERKSt10shared_ptrINS2_6BufferEERb')
UDP_SEND = re.compile(r'_ZN8eprosima7fastdds4rtps21UDPTransportInterface4send\S*Locator_t\S*$')
#: Pushes (or sends) the observer makes under gdb before it is killed (~2-4 s of control).
ARMED_AFTER = 2000
#: The rig's count of non-zero commands after which a random kill happens.
CONTROLLING = 300
#: The test's safety bound for a lost observer [s].
BOUND = 0.3


def _wait(condition: Any, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            msg = f'timed out after {timeout} s waiting for {what}'
            raise RuntimeError(msg)
        time.sleep(0.005)


def _mapping(pid: int, match: Any) -> list[tuple[int, int, int, str]]:
    """(start, end, offset, path) of the mappings of ``pid`` whose path ``match`` accepts."""
    found = []
    for line in Path(f'/proc/{pid}/maps').read_text().splitlines():
        fields = line.split()
        if len(fields) >= 6 and match(fields[5]):
            lo, hi = (int(x, 16) for x in fields[0].split('-'))
            found.append((lo, hi, int(fields[2], 16), fields[5]))
    return found


def _symbol(lib: str, pattern: re.Pattern[str]) -> tuple[int, int]:
    """(address, size) of the first symbol of ``lib`` whose mangled name matches ``pattern``."""
    out = subprocess.run(['nm', '-S', lib], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        fields = line.split()
        if len(fields) == 4 and fields[2] in 'TtWw' and pattern.fullmatch(fields[3]):
            return int(fields[0], 16), int(fields[1], 16)
    msg = f'no symbol {pattern.pattern} in {lib}'
    raise RuntimeError(msg)


def _lock_call(lib: str) -> int:
    """Offset of try_push's ``call interprocess_mutex::lock`` in ``lib``."""
    start, size = _symbol(lib, re.compile(re.escape(TRY_PUSH)))
    out = subprocess.run(['objdump', '-d', '--no-show-raw-insn', f'--start-address={start}',
                          f'--stop-address={start + size}', lib], capture_output=True, text=True,
                         check=True).stdout
    for line in out.splitlines():
        if 'call' in line and 'interprocess_mutex4lock' in line:
            return int(line.split(':')[0], 16)
    msg = f'no interprocess_mutex::lock call in try_push of {lib}'
    raise RuntimeError(msg)


def _shm_ports(pid: int) -> list[int]:
    """The Fast DDS shared-memory ports ``pid`` listens on (its ``dds.shm.<port>`` threads)."""
    ports = []
    for task in Path(f'/proc/{pid}/task').iterdir():
        name = (task / 'comm').read_text().strip().split('.')
        if name[:2] == ['dds', 'shm'] and name[2].isdigit():
            ports.append(int(name[2]))
    return sorted(ports)


def arm(observer: int, recorder: int, domain: int, shm: bool, launch_pid: int, stamp: Path,
        log: Path) -> subprocess.Popen[bytes]:
    """Attach gdb to the observer: kill it inside a send (holding the recorder's port lock).

    When it fires, gdb stops the launch script (SIGSTOP), writes the time to ``stamp`` and
    kills the observer.
    """
    def libs_of() -> list[tuple[int, int, int, str]]:
        return _mapping(observer, lambda p: 'libfastrtps.so' in p)

    _wait(lambda: any(off == 0 for _, _, off, _ in libs_of()), 60, 'the observer to load DDS')
    libs = libs_of()
    base = next(lo for lo, _, off, _ in libs if off == 0)
    lib = libs[0][3]
    # the recorder's user-data unicast ports (RTPS: 7400 + 250 domain + 11 + 2 participant id)
    user = 7400 + 250 * domain + 11
    ports: list[int] = []

    def recorder_ports() -> bool:
        ports[:] = [p for p in _shm_ports(recorder) if p >= user and (p - user) % 2 == 0]
        return bool(ports)

    if shm:  # shared memory: the lock of the recorder's data port, taken
        _wait(recorder_ports, 60, "the recorder's shared-memory port")

        def ranges() -> list[tuple[int, int]]:  # once the observer has opened them
            names = {f'/dev/shm/fastrtps_port{p}' for p in ports}
            return [(lo, hi) for lo, hi, _, _ in _mapping(observer, lambda x: x in names)]

        _wait(ranges, 30, "the observer to open the recorder's ports")
        where = base + _lock_call(lib)
        cond = ' || '.join(f'($rdi >= {lo} && $rdi < {hi})' for lo, hi in ranges())
        step = ['-ex', 'nexti']
    else:  # UDP: any send
        where = base + _symbol(lib, UDP_SEND)[0]
        cond = '1'
        step = []
    act = (f'python import os, signal, time; os.kill({launch_pid}, signal.SIGSTOP); '
           f"open('{stamp}.tmp', 'w').write(str(time.monotonic_ns())); "
           f"os.rename('{stamp}.tmp', '{stamp}')")
    cmd = ['gdb', '-nx', '-batch', '-iex', 'set auto-solib-add off', '-p', str(observer),
           '-ex', f'break *{where} if {cond}', '-ex', f'ignore 1 {ARMED_AFTER}',
           '-ex', 'continue', *step, '-ex', act, '-ex', 'kill']
    return subprocess.Popen(cmd, stdout=log.open('w'), stderr=subprocess.STDOUT)


def trial(transport: str, kill: str, domain: int, hold: float, tmp: Path) -> dict[str, Any]:
    """One run: the observer killed (``kill`` mode), time to the rig's first 0 V after it."""
    env = suite_env(domain)
    env['PYTHONUNBUFFERED'] = '1'
    bag = tmp / 'bag'
    out = tmp / 'launch.out'
    procs: list[subprocess.Popen[bytes]] = []
    launch = subprocess.Popen(
        ['bash', str(LAUNCH), '--hil', '--domain', str(domain), '--discovery', 'LOCALHOST',
         '--hil-timeout', '60', '--duration', '90', '--bag', str(bag), '--no-summary',
         '--group', 'none', '--dds-transport', transport],
        env=env, stdout=out.open('w'), stderr=subprocess.STDOUT, start_new_session=True)
    procs.append(launch)
    try:
        _wait(lambda: 'waiting up to' in out.read_text() or launch.poll() is not None, 60,
              'the launch script to wait for the rig')
        logs = Path(f'{bag}.logs')
        pids: dict[str, int] = {}

        def started() -> bool:
            pids.update(node_pids(logs))
            return {'observer', 'controller', 'recorder'} <= set(pids)

        _wait(started, 30, 'the nodes to start')
        stamp = tmp / 'kill_time'
        gdb = (arm(pids['observer'], pids['recorder'], domain, transport == 'shm',
                   launch.pid, stamp, tmp / 'gdb.txt')
               if kill == 'in-send' else None)
        progress = tmp / 'rig.progress'
        rig = subprocess.Popen([sys.executable, str(STANDIN), '--out', str(tmp / 'rig.json'),
                                '--progress', str(progress)], env=env,
                               stdout=(tmp / 'rig.out').open('w'), stderr=subprocess.STDOUT,
                               start_new_session=True)
        procs.append(rig)
        if gdb is None:
            def controlling() -> bool:
                text = progress.read_text() if progress.is_file() else ''
                return text.isdigit() and int(text) >= CONTROLLING
            _wait(controlling, 120, 'the controller to command the rig')
            os.kill(launch.pid, signal.SIGSTOP)
            t_kill = time.monotonic_ns()
            os.kill(pids['observer'], signal.SIGKILL)
        else:
            _wait(lambda: stamp.is_file() or gdb.poll() is not None, 120, 'the armed kill')
            if not stamp.is_file():
                msg = f'gdb ended without the kill: {(tmp / "gdb.txt").read_text()[-400:]}'
                raise RuntimeError(msg)
            t_kill = int(stamp.read_text())
            gdb.wait(timeout=30)
        time.sleep(max(0.0, hold - (time.monotonic_ns() - t_kill) / 1e9))
        os.kill(launch.pid, signal.SIGCONT)
        launch.wait(timeout=90)
        rig.send_signal(signal.SIGINT)
        rig.wait(timeout=30)
        data = json.loads((tmp / 'rig.json').read_text())
    finally:
        for proc in procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGCONT)
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
    delay = next(((t - t_kill) / 1e9 for (_, u), t in zip(data['commands'],
                                                            data['command_times_ns'],
                                                            strict=True)
                  if t >= t_kill and u == 0.0), None)
    return {'transport': transport, 'kill': kill, 'delay_s': delay}


def summary(delays: list[float | None], hold: float) -> dict[str, Any]:
    """Median, max and the count over the safety bound (a missing 0 V counts as ``hold``)."""
    x = np.array([hold if d is None else d for d in delays])
    return {'trials': len(delays), 'delay_ms': [round(v * 1e3, 1) for v in x],
            'p50_ms': round(float(np.median(x)) * 1e3, 1), 'max_ms': round(float(x.max()) * 1e3, 1),
            'over_bound': int((x >= BOUND).sum()), 'bound_ms': BOUND * 1e3}


def main() -> int:
    """Run the trials, print and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--domain', type=int, required=True, help='ROS_DOMAIN_ID to run on')
    parser.add_argument('--trials', type=int, default=3, help='rounds over the configurations')
    parser.add_argument('--transports', nargs='+', choices=('udp', 'shm'), default=['udp', 'shm'])
    parser.add_argument('--kills', nargs='+', choices=('random', 'in-send'),
                        default=['random', 'in-send'])
    parser.add_argument('--hold', type=float, default=5.0,
                        help='seconds the launch script is held from the kill')
    parser.add_argument('--out', type=Path, help='also write the JSON here')
    parser.add_argument('--work', type=Path, help='directory for the runs (kept while running)')
    args = parser.parse_args()
    results: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix='fail_safe_stall_', dir=args.work) as tmp:
        for r in range(args.trials):
            for transport in args.transports:
                for kill in args.kills:
                    where = Path(tmp) / f'{transport}_{kill}_{r}'
                    where.mkdir()
                    res = trial(transport, kill, args.domain, args.hold, where)
                    res['gdb'] = ((where / 'gdb.txt').read_text()[-300:]
                                  if (where / 'gdb.txt').is_file() else '')
                    print(json.dumps(res), file=sys.stderr, flush=True)
                    results.append(res)
    report = {'hold_s': args.hold, 'configurations': {
        f'{t}/{k}': summary([r['delay_s'] for r in results
                             if r['transport'] == t and r['kill'] == k], args.hold)
        for t in args.transports for k in args.kills}}
    text = json.dumps(report, indent=1)
    print(text)
    if args.out is not None:
        args.out.write_text(text + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
