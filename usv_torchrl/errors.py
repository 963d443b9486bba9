"""The errors that mean "the input is wrong", not "the code is wrong".

An entry point (``train``, ``evaluate``, ``export``, ``report``, ``scenario``) prints a
:class:`UserError` as one line on stderr and exits with status 1 (``usv_torchrl.cli``); any other
exception is a bug and keeps its traceback. Raise these where a user's mistake is detected (a bad
file, a bad option value), so that a genuine ``ValueError`` deep in the code is never mistaken
for one.

This module imports nothing from the package, so that every layer can raise these.
"""

from __future__ import annotations

__all__ = ["CheckpointError", "CheckpointNotFoundError", "ConfigError", "RunDirectoryError", "UserError"]


class UserError(Exception):
    """A problem with the user's input; ``str(err)`` is the whole message: it names the file or
    the key and says what is wrong."""


class ConfigError(UserError, ValueError):
    """A bad option value (``algo.collectors=3``, ``k_nearest=`` where it does not apply).

    A ``ValueError`` too, so that callers catching the old type still catch it."""


class CheckpointError(UserError, ValueError):
    """A file that is not a checkpoint this version can load: unreadable, not a checkpoint, refused
    as unsafe, a newer format, another algorithm family or another observation layout."""


class CheckpointNotFoundError(CheckpointError, FileNotFoundError):
    """No checkpoint at the path given (or no ``checkpoints/last.pt`` in the run directory)."""


class RunDirectoryError(UserError, FileExistsError):
    """The run directory already holds a run (and ``resume=`` was not given)."""
