"""The project's exception types; the CLI turns each into one ``error:`` line."""

from __future__ import annotations


class AmbError(Exception):
    """Base class of every error amb-codegen reports to the user."""

    exit_code = 2


class ConfigError(AmbError):
    """A configuration file is unreadable, malformed or out of range.

    Parameters
    ----------
    file : str
        The file the value came from (``<default>`` for the embedded configuration).
    key : str
        The dotted key, e.g. ``bearing.A.kx``; empty when the whole file is at fault.
    why : str
        One short sentence.
    """

    exit_code = 2

    def __init__(self, file: str, key: str, why: str) -> None:
        self.file = file
        self.key = key
        self.why = why
        where = f"{file}: {key}" if key else file
        super().__init__(f"{where}: {why}")


class DesignRejected(AmbError):
    """The design or its verification failed: the tool refuses to emit it (exit 1)."""

    exit_code = 1
