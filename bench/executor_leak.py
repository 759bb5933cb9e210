"""The spin-slice strategies of the EventsExecutor: memory per call, CPU per slice, wake latency.

Issue 9: a suite node's RSS grows by about 32 bytes per ``spin_until_future_complete`` call of
rclpy 7.1.6's EventsExecutor, and ``runtime.spin_slice`` makes one such call per slice (500 a
second in the plant). This benchmark measures candidate slice strategies that keep
``spin_slice``'s semantics — run ready callbacks for up to ``timeout`` seconds, end early when a
callback wakes the loop (``SuiteNode.wake_loop``), keep the node's deadline — each in a fresh
process on its own ROS domain:

* ``new_future``: a new ``Future`` per slice, ``spin_until_future_complete`` (main's code);
* ``reused_future``: one ``Future`` reused until a wake completes it;
* ``spin_once``: one ``EventsExecutor.spin_once(timeout)`` per slice (it returns after the
  first user callback, so every callback ends the slice);
* ``spin_once_loop``: ``spin_once`` in a loop until the slice's time is up or a callback woke
  the loop (the proposed ``runtime.spin_slice``);
* ``patched_dealloc``: ``new_future`` with pybind11's ``function_record`` deallocator patched
  through ctypes to also free the object (diagnostic only: it proves where the bytes go);
* ``single``: ``SingleThreadedExecutor.spin_once(timeout)``, for reference.

**Leak phase** (no traffic, ``--calls`` slices of timeout 0): RSS (``VmRSS``) growth per call,
the C heap's (glibc ``mallinfo2().uordblks``) and the Python heap's (``tracemalloc``) growth per
call with the size of the blocks that stay, the reference count the pybind11
``function_record`` type gains per call, and CPU per call (the calling thread and the process).

**Load phase**: a publisher process sends ``std_msgs/Float64`` (CDR bytes) on three topics at
``--rate`` Hz; the worker runs the slice loop for ``--load-seconds`` in five patterns:
``deadline`` (a 2 ms deadline and nothing dispatched: the plant, which polls its command),
``deadline_stream`` (the same plus one dispatched topic), ``stream`` (no deadline, three
dispatched topics: the observer), ``wake`` (one topic whose every callback wakes the loop) and
``thread_wake`` (another thread wakes the loop every 10 ms, as a stop signal's thread would).
Reported: CPU per second and per slice, deadline lateness, wake latency (from the wake — a
callback's or the other thread's — to the slice call returning), RSS growth.

Candidates run interleaved, ``--repeats`` times, on a shared 2-core machine: compare medians and
ratios, not single figures.

Usage: ``python bench/executor_leak.py [--calls 200000] [--load-seconds 10] [--repeats 2]
[--candidates a,b] [--scenarios a,b] [--out F]``
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import gc
import json
import os
import random
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any, ClassVar, NamedTuple, cast

import numpy as np

TOPICS = 3
#: Offsets in CPython's (3.11, 64-bit) PyTypeObject: tp_basicsize (checked) and tp_dealloc.
_TP_BASICSIZE = 32
_TP_DEALLOC = 48


class Scenario(NamedTuple):
    """A load pattern.

    Attributes:
        topics: Dispatched topics (of the publisher's :data:`TOPICS`, 500 Hz each).
        period: Deadline period [s] (None: no deadline, slices of ``poll``).
        wake_every: A callback wakes the loop every this many callbacks (0: never).
        thread_wake: Another thread wakes the loop every 10 ms while it spins.
    """

    topics: int
    period: float | None
    wake_every: int = 0
    thread_wake: bool = False


SCENARIOS: dict[str, Scenario] = {
    'deadline': Scenario(0, 0.002),
    'deadline_stream': Scenario(1, 0.002),
    'stream': Scenario(3, None),
    'wake': Scenario(1, None, wake_every=1),
    'thread_wake': Scenario(0, None, thread_wake=True),
}
FLOAT64_HEADER = b'\x00\x01\x00\x00'  # CDR little endian, no options


def rss_bytes() -> int:
    """This process's resident set size [bytes] (``VmRSS`` of /proc/self/status)."""
    with open('/proc/self/status', encoding='ascii') as status:
        for line in status:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) * 1024
    msg = 'VmRSS not found in /proc/self/status'
    raise RuntimeError(msg)


class _MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        'arena', 'ordblks', 'smblks', 'hblks', 'hblkhd', 'usmblks', 'fsmblks', 'uordblks',
        'fordblks', 'keepcost')]


def _malloc_in_use() -> Callable[[], int] | None:
    """A function returning the bytes the C heap has handed out (glibc), or None elsewhere."""
    try:
        libc = ctypes.CDLL('libc.so.6')
        mallinfo2 = libc.mallinfo2
    except (OSError, AttributeError):
        return None
    mallinfo2.restype = _MallInfo2
    return lambda: int(mallinfo2().uordblks)


def _pct(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


# ---------------------------------------------------------------------------- the strategies
class Probe:
    """What a strategy needs from the node: its deadline and :meth:`on_deadline` (SuiteNode's)."""

    def __init__(self, period: float | None) -> None:
        self.period = period
        self.deadline: float | None = None
        self.lateness: list[float] = []

    def on_deadline(self, now: float) -> None:
        """Keep an absolute schedule, as the plant does, and record how late the call came."""
        assert self.deadline is not None
        if self.period is None:
            self.deadline = None
            return
        self.lateness.append(now - self.deadline)
        nxt = self.deadline + self.period
        self.deadline = nxt if nxt > now else now + self.period


def slice_timeout(node: Probe, poll: float) -> float | None:
    """``spin_slice``'s start: keep a due deadline (→ None) or return the slice's timeout."""
    now = time.monotonic()
    deadline = node.deadline
    if deadline is not None and now >= deadline:
        node.on_deadline(now)
        return None
    return poll if deadline is None else min(poll, deadline - now)


def keep_deadline(node: Probe) -> None:
    """``spin_slice``'s end: call :meth:`Probe.on_deadline` if the deadline is due."""
    deadline = node.deadline
    if deadline is not None:
        now = time.monotonic()
        if now >= deadline:
            node.on_deadline(now)


class Strategy:
    """One way to spin a slice; :meth:`wake` is what ``SuiteNode.wake_loop`` would do."""

    name: ClassVar[str] = ''
    executor_kind: ClassVar[str] = 'events'

    def __init__(self, executor: Any, node: Probe) -> None:
        self.executor = executor
        self.node = node

    def slice(self, poll: float) -> None:
        """Run callbacks for up to ``poll`` seconds (or to the deadline), then keep it."""
        raise NotImplementedError

    def wake(self) -> None:
        """End the current slice early (from a callback, or from another thread)."""

    @property
    def spinning(self) -> bool:
        """Whether a slice is running."""
        return False


class NewFuture(Strategy):
    """Main's ``runtime.spin_slice``: a new Future per slice, ``spin_until_future_complete``."""

    name = 'new_future'

    def __init__(self, executor: Any, node: Probe) -> None:
        from rclpy.task import Future  # noqa: PLC0415

        super().__init__(executor, node)
        self._new: Any = cast(Any, Future)
        self._wake: Any = None

    def slice(self, poll: float) -> None:  # noqa: D102
        timeout = slice_timeout(self.node, poll)
        if timeout is None:
            return
        wake = self._new()
        self._wake = wake
        self.executor.spin_until_future_complete(wake, timeout_sec=timeout)
        self._wake = None
        keep_deadline(self.node)

    def wake(self) -> None:  # noqa: D102
        wake = self._wake
        if wake is not None and not wake.done():
            wake.set_result(None)

    @property
    def spinning(self) -> bool:  # noqa: D102
        return self._wake is not None


class ReusedFuture(Strategy):
    """One Future for every slice until a wake completes it (then a new one)."""

    name = 'reused_future'

    def __init__(self, executor: Any, node: Probe) -> None:
        from rclpy.task import Future  # noqa: PLC0415

        super().__init__(executor, node)
        self._new: Any = cast(Any, Future)
        self._future: Any = self._new()
        self._spinning = False

    def slice(self, poll: float) -> None:  # noqa: D102
        timeout = slice_timeout(self.node, poll)
        if timeout is None:
            return
        if self._future.done():
            self._future = self._new()
        self._spinning = True
        self.executor.spin_until_future_complete(self._future, timeout_sec=timeout)
        self._spinning = False
        keep_deadline(self.node)

    def wake(self) -> None:  # noqa: D102
        if self._spinning and not self._future.done():
            self._future.set_result(None)

    @property
    def spinning(self) -> bool:  # noqa: D102
        return self._spinning


class SpinOnce(Strategy):
    """One ``spin_once(timeout)`` per slice: it returns after the first user callback.

    Nothing can end it from another thread.
    """

    name = 'spin_once'

    def __init__(self, executor: Any, node: Probe) -> None:
        super().__init__(executor, node)
        self._spinning = False

    def slice(self, poll: float) -> None:  # noqa: D102
        timeout = slice_timeout(self.node, poll)
        if timeout is None:
            return
        self._spinning = True
        try:
            self.executor.spin_once(timeout_sec=timeout)
        finally:
            self._spinning = False
        keep_deadline(self.node)

    @property
    def spinning(self) -> bool:  # noqa: D102
        return self._spinning


class SpinOnceLoop(Strategy):
    """``spin_once`` until the slice's time is up or the loop was woken (the proposal).

    From a callback a wake only sets a flag (``spin_once`` returns after the callback anyway);
    from another thread it also queues a no-op task, which ends the executor's wait at once.
    """

    name = 'spin_once_loop'

    def __init__(self, executor: Any, node: Probe) -> None:
        super().__init__(executor, node)
        self._woken = False
        self._spinning = False
        self._spin_thread = 0

    def slice(self, poll: float) -> None:  # noqa: D102
        timeout = slice_timeout(self.node, poll)
        if timeout is None:
            return
        end = time.monotonic() + timeout
        spin_once = self.executor.spin_once
        self._woken = False
        self._spin_thread = threading.get_ident()
        self._spinning = True
        try:
            while True:
                spin_once(timeout_sec=timeout)
                if self._woken:
                    break
                timeout = end - time.monotonic()
                if timeout <= 0.0:
                    break
        finally:
            self._spinning = False
        keep_deadline(self.node)

    def wake(self) -> None:  # noqa: D102
        if not self._spinning:
            return
        self._woken = True
        if threading.get_ident() != self._spin_thread:
            self.executor.create_task(_no_task)

    @property
    def spinning(self) -> bool:  # noqa: D102
        return self._spinning


def _no_task() -> None:
    """A task that does nothing; queued from another thread, it ends a ``spin_once``."""


class PatchedDealloc(NewFuture):
    """``new_future`` with the pybind11 function_record deallocator fixed in place (ctypes)."""

    name = 'patched_dealloc'

    def __init__(self, executor: Any, node: Probe) -> None:
        super().__init__(executor, node)
        self.patched = patch_function_record_dealloc(function_record_type(executor))

    def restore(self) -> None:
        """Put the original deallocator back (before the interpreter shuts down)."""
        self.patched.restore()


class Single(SpinOnce):
    """``SingleThreadedExecutor.spin_once(timeout)`` (the Python wait-set executor)."""

    name = 'single'
    executor_kind = 'single'


STRATEGIES: dict[str, type[Strategy]] = {cls.name: cls for cls in (
    NewFuture, ReusedFuture, SpinOnce, SpinOnceLoop, PatchedDealloc, Single)}


# ---------------------------------------------------------------------------- the leak's cause
class _Capture:
    """A duck-typed future that keeps the done callback the executor registers on it."""

    def __init__(self) -> None:
        self.callbacks: list[Any] = []

    def add_done_callback(self, callback: Any) -> None:
        self.callbacks.append(callback)

    def remove_done_callback(self, _callback: Any) -> bool:
        return True


def function_record_type(executor: Any) -> type:
    """The pybind11 ``function_record`` heap type of ``spin_until_future_complete``'s callback.

    The callback the executor creates per call is a ``builtin_function_or_method`` whose
    ``__self__`` is the function record object.
    """
    capture = _Capture()
    executor.spin_until_future_complete(capture, timeout_sec=0.0)
    callback = capture.callbacks[0]
    return type(callback.__self__)


class DeallocPatch:
    """The fixed deallocator of :func:`patch_function_record_dealloc`, installed in a type."""

    def __init__(self, slot: ctypes.c_void_p, original: int, keep: list[Any]) -> None:
        self._slot = slot
        self._original = original
        self._keep = keep

    def restore(self) -> None:
        """Reinstate the original ``tp_dealloc``."""
        self._slot.value = self._original


def patch_function_record_dealloc(record_type: type) -> DeallocPatch:
    """Make ``record_type``'s deallocator also free the object and release its type.

    pybind11 3.0's ``function_record`` deallocator destroys the C++ record but neither frees the
    24-byte Python object (``PyObject_Free``) nor drops the reference to its heap type that
    ``PyObject_New`` took; later pybind11 does both. This wraps the original ``tp_dealloc`` with
    those two calls. Diagnostic only (ctypes into a type slot, CPython 3.11 64-bit layout).

    Raises:
        RuntimeError: If the type's layout is not the one expected.
    """
    addr = id(record_type)
    if ctypes.c_ssize_t.from_address(addr + _TP_BASICSIZE).value != record_type.__basicsize__:
        msg = 'unexpected PyTypeObject layout'
        raise RuntimeError(msg)
    dealloc_t = ctypes.PYFUNCTYPE(None, ctypes.c_void_p)
    slot = ctypes.c_void_p.from_address(addr + _TP_DEALLOC)
    original_addr = int(slot.value or 0)
    original = dealloc_t(original_addr)
    free = ctypes.pythonapi.PyObject_Free
    free.argtypes = [ctypes.c_void_p]
    free.restype = None
    decref = ctypes.pythonapi.Py_DecRef
    decref.argtypes = [ctypes.c_void_p]
    decref.restype = None

    def fixed(obj: int) -> None:
        original(obj)
        free(obj)
        decref(addr)

    wrapper = dealloc_t(fixed)
    slot.value = ctypes.cast(wrapper, ctypes.c_void_p).value
    return DeallocPatch(slot, original_addr, [original, wrapper, free, decref])


# ---------------------------------------------------------------------------- worker processes
def _make(kind: str) -> tuple[Any, Any]:
    """Initialise rclpy; a node and an executor of ``kind`` with the node added."""
    import rclpy  # noqa: PLC0415
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
    from rclpy.experimental.events_executor import EventsExecutor  # noqa: PLC0415

    rclpy.init()
    node = rclpy.create_node(f'leak_probe_{os.getpid()}')
    executor = EventsExecutor() if kind == 'events' else SingleThreadedExecutor()
    executor.add_node(node)
    executor.spin_once(timeout_sec=0.05)
    return node, executor


def _teardown(strategy: Strategy, node: Any, executor: Any) -> None:
    from rclpy.utilities import try_shutdown  # noqa: PLC0415

    if isinstance(strategy, PatchedDealloc):
        strategy.restore()
    executor.remove_node(node)
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    try_shutdown()


def leak_worker(name: str, calls: int) -> dict[str, Any]:
    """Idle slices of timeout 0: memory and CPU per call."""
    cls = STRATEGIES[name]
    node, executor = _make(cls.executor_kind)
    probe = Probe(None)
    strategy = cls(executor, probe)
    record_type = (function_record_type(executor) if cls.executor_kind == 'events' else None)
    malloc_in_use = _malloc_in_use()
    for _ in range(min(5000, calls)):
        strategy.slice(0.0)
    gc.collect()
    gc.freeze()  # as the nodes do after start-up
    r0 = rss_bytes()
    m0 = malloc_in_use() if malloc_in_use else 0
    refs0 = sys.getrefcount(record_type) if record_type is not None else 0
    t0, p0, w0 = time.thread_time(), time.process_time(), time.perf_counter()
    for _ in range(calls):
        strategy.slice(0.0)
    t1, p1, w1 = time.thread_time(), time.process_time(), time.perf_counter()
    refs1 = sys.getrefcount(record_type) if record_type is not None else 0
    gc.collect()
    r1 = rss_bytes()
    m1 = malloc_in_use() if malloc_in_use else 0
    # the Python heap, separately (tracemalloc's own bookkeeping would inflate RSS above)
    traced_calls = min(calls, 20000)
    tracemalloc.start(1)
    before = tracemalloc.take_snapshot()
    for _ in range(traced_calls):
        strategy.slice(0.0)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, 'filename'))
    sizes = collections.Counter(t.size for t in after.traces)
    sizes.subtract(collections.Counter(t.size for t in before.traces))
    block, count = max(sizes.items(), key=lambda kv: kv[1], default=(0, 0))
    _teardown(strategy, node, executor)
    return {
        'calls': calls,
        'rss_bytes_per_call': (r1 - r0) / calls,
        'c_heap_bytes_per_call': (m1 - m0) / calls if malloc_in_use else None,
        'python_heap_bytes_per_call': grown / traced_calls,
        'python_heap_new_blocks': {'size_bytes': block, 'per_call': count / traced_calls},
        'function_record_type_refs_per_call': (refs1 - refs0) / calls if record_type else None,
        'cpu_us_per_call': (t1 - t0) / calls * 1e6,
        'process_cpu_us_per_call': (p1 - p0) / calls * 1e6,
        'wall_us_per_call': (w1 - w0) / calls * 1e6,
    }


def load_worker(name: str, scenario: str, seconds: float) -> dict[str, Any]:
    """The slice loop under traffic from the publisher process (see :data:`SCENARIOS`)."""
    from std_msgs.msg import Float64  # noqa: PLC0415

    topics, period, wake_every, thread_wake = SCENARIOS[scenario]
    cls = STRATEGIES[name]
    node, executor = _make(cls.executor_kind)
    probe = Probe(period)
    strategy = cls(executor, probe)
    state = {'callbacks': 0, 'wake_ns': 0}

    def on_message(_data: bytes) -> None:
        state['callbacks'] += 1
        if wake_every and state['callbacks'] % wake_every == 0:
            state['wake_ns'] = time.perf_counter_ns()
            strategy.wake()

    subs = [node.create_subscription(Float64, f'/bench/t{i}', on_message, 10, raw=True)
            for i in range(topics)]
    give_up = time.monotonic() + 60.0
    while topics and (state['callbacks'] < 200 * topics
                      or any(s.get_publisher_count() < 1 for s in subs)):
        if time.monotonic() > give_up:
            msg = 'no traffic from the publisher within 60 s'
            raise RuntimeError(msg)
        strategy.slice(0.05)
    if period is not None:
        probe.deadline = time.monotonic() + period
    gc.collect()
    gc.freeze()
    state['callbacks'] = 0
    probe.lateness.clear()
    latencies: list[float] = []
    slices = 0
    stop_waker = threading.Event()

    def waker() -> None:  # thread_wake: wake the loop from another thread every 10 ms
        while not stop_waker.wait(0.01):
            if strategy.spinning:
                state['wake_ns'] = time.perf_counter_ns()
                strategy.wake()

    thread = threading.Thread(target=waker, daemon=True) if thread_wake else None
    r0 = rss_bytes()
    t0, p0, w0 = time.thread_time(), time.process_time(), time.monotonic()
    end = w0 + seconds
    if thread is not None:
        thread.start()
    while time.monotonic() < end:
        strategy.slice(0.05)
        slices += 1
        if state['wake_ns']:
            latencies.append((time.perf_counter_ns() - state['wake_ns']) * 1e-3)
            state['wake_ns'] = 0
    t1, p1, w1 = time.thread_time(), time.process_time(), time.monotonic()
    r1 = rss_bytes()
    if thread is not None:
        stop_waker.set()
        thread.join()
    callbacks = state['callbacks']
    late_us = [x * 1e6 for x in probe.lateness]
    for sub in subs:
        node.destroy_subscription(sub)
    _teardown(strategy, node, executor)
    elapsed = w1 - w0
    return {
        'seconds': elapsed, 'slices': slices, 'callbacks': callbacks,
        'cpu_percent': 100.0 * (p1 - p0) / elapsed,
        'main_thread_cpu_percent': 100.0 * (t1 - t0) / elapsed,
        'cpu_us_per_slice': (t1 - t0) / max(slices, 1) * 1e6,
        'cpu_us_per_callback': (t1 - t0) / max(callbacks, 1) * 1e6,
        'deadline_lateness_us': {'p50': _pct(late_us, 50), 'p99': _pct(late_us, 99),
                                 'max': max(late_us) if late_us else None,
                                 'over_one_period': sum(1 for x in late_us if period
                                                        and x > period * 1e6)},
        'wake_latency_us': {'count': len(latencies), 'p50': _pct(latencies, 50),
                            'p99': _pct(latencies, 99),
                            'max': max(latencies) if latencies else None},
        'rss_kb_per_s': (r1 - r0) / 1024 / elapsed,
    }


def publisher(rate: float) -> int:
    """Publish ``Float64`` CDR bytes on :data:`TOPICS` topics at ``rate`` Hz until SIGTERM."""
    import rclpy  # noqa: PLC0415
    from rclpy.utilities import try_shutdown  # noqa: PLC0415
    from std_msgs.msg import Float64  # noqa: PLC0415

    stop: list[int] = []

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        stop.append(signum)

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    rclpy.init()
    node: Any = rclpy.create_node('leak_bench_pub')
    pubs = [node.create_publisher(Float64, f'/bench/t{i}', 10) for i in range(TOPICS)]
    step = 1.0 / rate
    nxt = time.monotonic()
    k = 0
    while not stop:
        k += 1
        payload = FLOAT64_HEADER + struct.pack('<d', float(k))
        for pub in pubs:
            pub.publish(payload)
        nxt += step
        delay = nxt - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            nxt = time.monotonic()
    node.destroy_node()
    try_shutdown()
    return 0


# ---------------------------------------------------------------------------- orchestration
def _env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def _domain() -> int:
    return random.randint(150, 230)


def _run_worker(args: list[str], domain: int, timeout: float) -> dict[str, Any]:
    with tempfile.NamedTemporaryFile(suffix='.json', delete=False) as tmp:
        out = Path(tmp.name)
    try:
        proc = subprocess.run([sys.executable, __file__, *args, '--result', str(out)],
                              env=_env(domain), capture_output=True, text=True,
                              timeout=timeout, check=False)
        if proc.returncode != 0:
            return {'error': f'worker {args} exited {proc.returncode}: {proc.stderr[-2000:]}'}
        result: dict[str, Any] = json.loads(out.read_text())
        return result
    finally:
        out.unlink(missing_ok=True)


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def _summarise(runs: dict[str, list[dict[str, Any]]], base: str,
               scenarios: list[str]) -> dict[str, Any]:
    """Medians over the repeats, CPU also as a ratio to ``base``."""
    def med(name: str, *path: str) -> float | None:
        values = []
        for run in runs.get(name, []):
            node: Any = run
            for key in path:
                node = node.get(key) if isinstance(node, dict) else None
            if isinstance(node, int | float):
                values.append(float(node))
        return _median(values)

    out: dict[str, Any] = {}
    for name in runs:
        row: dict[str, Any] = {
            'rss_bytes_per_call': med(name, 'leak', 'rss_bytes_per_call'),
            'c_heap_bytes_per_call': med(name, 'leak', 'c_heap_bytes_per_call'),
            'python_heap_bytes_per_call': med(name, 'leak', 'python_heap_bytes_per_call'),
            'function_record_type_refs_per_call':
                med(name, 'leak', 'function_record_type_refs_per_call'),
            'idle_cpu_us_per_call': med(name, 'leak', 'cpu_us_per_call'),
        }
        for scenario in scenarios:
            row[scenario] = {
                'cpu_percent': med(name, scenario, 'cpu_percent'),
                'cpu_us_per_slice': med(name, scenario, 'cpu_us_per_slice'),
                'cpu_us_per_callback': med(name, scenario, 'cpu_us_per_callback'),
                'slices_per_s': None,
                'deadline_lateness_p99_us': med(name, scenario, 'deadline_lateness_us', 'p99'),
                'wake_latency_p50_us': med(name, scenario, 'wake_latency_us', 'p50'),
                'wake_latency_p99_us': med(name, scenario, 'wake_latency_us', 'p99'),
                'rss_kb_per_s': med(name, scenario, 'rss_kb_per_s'),
            }
            slices, secs = med(name, scenario, 'slices'), med(name, scenario, 'seconds')
            if slices is not None and secs:
                row[scenario]['slices_per_s'] = slices / secs
        out[name] = row
    for row in out.values():
        for scenario in scenarios:
            mine, ref = row[scenario]['cpu_percent'], out.get(base, {}).get(scenario, {}).get(
                'cpu_percent')
            row[scenario]['cpu_ratio_to_' + base] = mine / ref if mine and ref else None
        mine, ref = row['idle_cpu_us_per_call'], out.get(base, {}).get('idle_cpu_us_per_call')
        row['idle_cpu_ratio_to_' + base] = mine / ref if mine and ref else None
    return out


def run_candidates(args: argparse.Namespace, names: list[str],
                   scenarios: list[str]) -> dict[str, list[dict[str, Any]]]:
    """Every candidate's workers, ``args.repeats`` times, interleaved (results per candidate)."""
    runs: dict[str, list[dict[str, Any]]] = {n: [] for n in names}
    for repeat in range(args.repeats):
        domain = _domain()
        pub = None
        if args.load_seconds > 0 and scenarios:
            pub = subprocess.Popen([sys.executable, __file__, '--publisher', '--rate',
                                    str(args.rate)], env=_env(domain),
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            turn = repeat % len(names)  # each repeat starts with another candidate
            for name in names[turn:] + names[:turn]:
                run: dict[str, Any] = {}
                if args.calls > 0:
                    run['leak'] = _run_worker(
                        ['--worker', name, '--calls', str(args.calls)],
                        random.choice([d for d in range(150, 231) if d != domain]),
                        timeout=args.calls * 2e-3 + 300)
                if pub is not None:
                    for scenario in scenarios:
                        run[scenario] = _run_worker(
                            ['--worker', name, '--scenario', scenario, '--load-seconds',
                             str(args.load_seconds)], domain, timeout=args.load_seconds + 180)
                runs[name].append(run)
                print(f'{name}: {json.dumps(run)}', file=sys.stderr)
        finally:
            if pub is not None:
                pub.send_signal(signal.SIGTERM)
                try:
                    pub.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    pub.kill()
                    pub.wait()
    return runs


def main(argv: list[str] | None = None) -> int:
    """Run every candidate (or one worker role) and print (or write) the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--calls', type=int, default=200_000,
                        help='idle slices per candidate (0: skip the leak phase)')
    parser.add_argument('--load-seconds', type=float, default=10.0,
                        help='measured seconds per load pattern (0: skip the load phase)')
    parser.add_argument('--rate', type=float, default=500.0, help='publication rate [Hz]')
    parser.add_argument('--repeats', type=int, default=2, help='interleaved repetitions')
    parser.add_argument('--candidates', default=','.join(STRATEGIES),
                        help=f'comma-separated, of {", ".join(STRATEGIES)}')
    parser.add_argument('--scenarios', default=','.join(SCENARIOS),
                        help=f'load patterns, comma-separated, of {", ".join(SCENARIOS)}')
    parser.add_argument('--out', type=Path, help='also write the JSON here')
    parser.add_argument('--worker', help=argparse.SUPPRESS)
    parser.add_argument('--scenario', help=argparse.SUPPRESS)
    parser.add_argument('--publisher', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--result', type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.publisher:
        return publisher(args.rate)
    if args.worker:
        result = (load_worker(args.worker, args.scenario, args.load_seconds) if args.scenario
                  else leak_worker(args.worker, args.calls))
        args.result.write_text(json.dumps(result), encoding='utf-8')
        return 0
    names = [n for n in args.candidates.split(',') if n]
    scenarios = [n for n in args.scenarios.split(',') if n]
    unknown = [n for n in names if n not in STRATEGIES] + [
        n for n in scenarios if n not in SCENARIOS]
    if unknown:
        parser.error(f'unknown candidates or scenarios {unknown}; choose from '
                     f'{list(STRATEGIES)} and {list(SCENARIOS)}')
    runs = run_candidates(args, names, scenarios)
    import rclpy  # noqa: PLC0415

    report = {
        'machine': {'cpus': os.cpu_count(), 'load_avg_1m_at_end': os.getloadavg()[0]},
        'versions': {'python': sys.version.split()[0],
                     'rclpy': _version('ros-jazzy-rclpy'), 'rclpy_module': rclpy.__file__},
        'settings': {'calls': args.calls, 'load_seconds': args.load_seconds, 'rate_hz': args.rate,
                     'topics': TOPICS, 'repeats': args.repeats,
                     'scenarios': {k: v._asdict() for k, v in SCENARIOS.items()}},
        'summary': _summarise(runs, names[0], scenarios),
        'runs': runs,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + '\n', encoding='utf-8')
    return 0


def _version(dist: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version  # noqa: PLC0415

    try:
        return version(dist)
    except PackageNotFoundError:
        return None


if __name__ == '__main__':
    sys.exit(main())
