"""The one exception root of the host tools and the exit-code table of every program.

Every error a user can cause or meet (bad file, field or argument; a tool or run that failed)
is a RigError or a subclass; `rig` prints its message as one line and exits with its
`exit_code`. The numbers are those of every program of the rig, C and Python alike
(README.md "Exit status", cli/cli_args.h):
"""

from __future__ import annotations

EXIT_OK = 0  # done; long-running programs (bridge, log, nodes): stopped by a signal
EXIT_CHECKS_FAILED = 1  # ran, but a check it was asked to judge failed (--strict)
EXIT_USAGE = 2  # bad input: argument, file, field, parameter; nothing ran
EXIT_RUNTIME = 3  # failed while running: a tool or runner failed, bus gone, write failed
EXIT_INPUT_PROBLEMS = 4  # results written, but the input had problems (listed)
EXIT_INTERRUPTED = 130  # interrupted (SIGINT) before it was done


class RigError(Exception):
    """A user-facing error: bad file, bad field, missing tool. The message says what and where.

    `exit_code` is the process exit status `rig` uses for it (default: the class's,
    EXIT_USAGE for RigError).
    """

    default_exit_code = EXIT_USAGE

    def __init__(self, message: str, exit_code: int | None = None) -> None:
        super().__init__(message)
        self.exit_code = self.default_exit_code if exit_code is None else exit_code


class RigRuntimeError(RigError):
    """A run, solve or tool that failed (exit EXIT_RUNTIME)."""

    default_exit_code = EXIT_RUNTIME


class CampaignError(RigRuntimeError):
    """A runner of the paper campaign failed or wrote something the campaign cannot use."""
