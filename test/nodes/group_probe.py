"""Two nodes in one process through ``runtime.loop.run_nodes`` (a test helper, run as a script).

usage: group_probe.py fail|leave|until|raise

Node ``a`` and node ``b`` each print what the runtime does to them (fail_safe, shutdown). In
``fail`` a ends with status 1 after 0.2 s; in ``leave`` a ends with 0 after 0.2 s and b, which
counts its timer ticks, after 0.6 s; in ``until`` a ends with 0 and the group runs until a;
in ``raise`` b's timer raises.
"""

from __future__ import annotations

import sys

from barrel_ros.nodes.runtime.exits import EXIT_FAILURE, EXIT_OK
from barrel_ros.nodes.runtime.loop import run_nodes
from barrel_ros.nodes.runtime.suite_node import SuiteNode

MODE = sys.argv[1]


class _Probe(SuiteNode):
    def __init__(self, name: str, end_after: float | None, code: int,
                 raises: bool = False) -> None:
        super().__init__(name)
        self.ticks = 0
        self._end_after = end_after
        self._code = code
        self._raises = raises
        self.create_timer(0.01, self._tick)

    def _tick(self) -> None:
        self.ticks += 1
        if self._raises and self.ticks == 20:
            raise ValueError('probe b broke')
        if self._end_after is not None and self.ticks * 0.01 >= self._end_after:
            self.finish(self._code, f'{self.get_name()} done')

    def fail_safe(self, reason: str) -> None:
        print(f'{self.get_name()}: fail_safe({reason})', flush=True)

    def on_shutdown(self) -> None:
        print(f'{self.get_name()}: shutdown after {self.ticks} ticks', flush=True)


def _a() -> SuiteNode:
    return _Probe('a', None if MODE == 'raise' else 0.2,
                  EXIT_FAILURE if MODE == 'fail' else EXIT_OK)


def _b() -> SuiteNode:
    return _Probe('b', 0.6 if MODE == 'leave' else None, EXIT_OK, raises=MODE == 'raise')


if __name__ == '__main__':
    sys.exit(run_nodes([_a, _b], usage='group_probe', argv=sys.argv[:1],
                       until='a' if MODE == 'until' else ''))
