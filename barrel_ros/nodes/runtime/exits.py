"""Exit statuses and the two errors that end a node: at start-up, and while running."""

from __future__ import annotations

#: Exit status of a clean run (finished, or stopped by SIGINT/SIGTERM).
EXIT_OK = 0
#: Exit status of a run-time failure (lockstep timeout, lost stream, bag error).
EXIT_FAILURE = 1
#: Exit status of a configuration error found at start-up (parameter out of range, bad file).
EXIT_CONFIG = 2


class StartupError(Exception):
    """The node cannot start; the message says which parameter or resource and how to fix it.

    Attributes:
        exit_code: Process exit status to use.
    """

    def __init__(self, message: str, exit_code: int = EXIT_CONFIG) -> None:
        super().__init__(message)
        self.exit_code = exit_code


class RunError(Exception):
    """The run failed while running (raised from callbacks, reported, non-zero exit)."""
