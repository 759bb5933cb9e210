"""Stop signals (SIGINT, SIGTERM, SIGHUP), acted on the moment they arrive."""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable

from barrel_ros.nodes.runtime.exits import EXIT_FAILURE


class StopSignals:
    """SIGINT/SIGTERM/SIGHUP, acted on by a thread of their own, not after the loop's slice.

    Python runs its signal handlers only between bytecodes of the main thread, which can be
    blocked in the executor's C++ wait for a whole spin slice. So the C-level handler's wake-up
    byte (:func:`signal.set_wakeup_fd`, written at once by whichever thread the kernel
    delivered the signal to) is read by a daemon thread, which records the signal and calls
    :attr:`on_signal` (the spin loop's: every node's ``on_stop_signal``, where the controller
    publishes 0 V within a sample period of the signal, then the end of the current slice).
    The Python-level handler only records the signal, in case the thread has not.
    """

    #: The signals that stop a node (SIGHUP: the terminal or the launch script went away).
    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self) -> None:
        self.received: list[str] = []
        #: Called from the signal thread with the first signal's name.
        self.on_signal: Callable[[str], None] | None = None
        #: The parent process at start-up: if it goes away (the launch script was killed) the
        #: node is orphaned, and stops failing safe rather than run unsupervised.
        self.parent = os.getppid()
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        for signum in self.SIGNALS:
            signal.signal(signum, self._handler)
        signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        self._thread = threading.Thread(target=self._wait, args=(read_fd,),
                                        name='stop-signals', daemon=True)
        self._thread.start()

    def _handler(self, signum: int, _frame: object) -> None:
        if not self.received:
            self.received.append(signal.Signals(signum).name)

    def _wait(self, read_fd: int) -> None:
        while True:
            data = os.read(read_fd, 64)
            if not data:
                return
            for signum in data:
                if signum in self.SIGNALS:
                    self._act(signal.Signals(signum).name)

    def _act(self, name: str) -> None:
        self.received.append(name)
        on_signal = self.on_signal
        if on_signal is not None:
            on_signal(self.received[0])

    def orphaned(self) -> bool:
        """Whether the parent process went away (never for a child of init)."""
        return self.parent != 1 and os.getppid() != self.parent

    def exit_status(self) -> int:
        """128 + the first signal's number (130 SIGINT, 143 SIGTERM, 129 SIGHUP), as shells do."""
        name = self.received[0] if self.received else ''
        try:
            return 128 + int(signal.Signals[name])
        except KeyError:
            return EXIT_FAILURE  # an external shutdown, or the parent went away

    def __bool__(self) -> bool:
        return bool(self.received)
