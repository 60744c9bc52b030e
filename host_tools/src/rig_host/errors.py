"""The one error type the CLI turns into a clear message and a non-zero exit."""

from __future__ import annotations


class RigError(Exception):
    """A user-facing error: bad file, bad field, missing tool. The message says what and where.

    `exit_code` is the process exit status `rig` uses for it (2 = bad input, 3 = runtime).
    """

    def __init__(self, message: str, exit_code: int = 2) -> None:
        super().__init__(message)
        self.exit_code = exit_code
