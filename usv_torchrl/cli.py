"""One-line errors at every entry point (``train``, ``evaluate``, ``export``, ``report``, ``scenario``).

A user's mistake (a missing or unreadable file, a file that is not a checkpoint, a bad option
value, ...) prints ONE line, ``<prog>: error: <what is wrong, naming the file or key>``, on stderr
and exits with status 1; a command line Hydra cannot compose exits with status 2. Anything else is
a bug and keeps its full traceback. ``HYDRA_FULL_ERROR=1`` shows the traceback of user errors too.

* :func:`exit_on_user_error` wraps an entry point's work (inside a Hydra task function: Hydra
  catches exceptions there and prints a traceback, but not ``SystemExit``).
* :func:`run_hydra` runs a ``@hydra.main`` function so that its composition errors
  (``algo.tau=abc``, ``algo.tua=0.1``) are one line too.

Imports nothing heavy: the scenario CLI uses it without torch.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from typing import Any, Callable, Iterator, NoReturn

from usv_torchrl.errors import UserError
from usv_torchrl.scenario.errors import ScenarioError

__all__ = ["DEBUG_ENV", "debug_requested", "exit_on_user_error", "fail", "run_hydra", "user_error_types"]

#: Set to 1 for full tracebacks of user errors too (Hydra's own switch, so one name serves all).
DEBUG_ENV = "HYDRA_FULL_ERROR"
#: True while :func:`run_hydra` has set ``DEBUG_ENV`` itself (to receive Hydra's exceptions).
_forced_by_us = False


def debug_requested() -> bool:
    """Whether the user asked for full tracebacks (``HYDRA_FULL_ERROR=1``, as Hydra reads it)."""
    return os.environ.get(DEBUG_ENV) == "1" and not _forced_by_us


def user_error_types(*also: type[BaseException]) -> tuple[type[BaseException], ...]:
    """What counts as a user error: :class:`UserError`, an invalid scenario file (``ScenarioError``,
    ``NoPathError`` included) and the entry point's ``also``."""
    return (UserError, ScenarioError, *also)


def one_line(message: str) -> str:
    """``message`` on one line (Hydra's and OmegaConf's span several)."""
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


def fail(prog: str, message: str, status: int = 1) -> NoReturn:
    print(f"{prog}: error: {one_line(message)}", file=sys.stderr)
    raise SystemExit(status)


@contextmanager
def exit_on_user_error(prog: str, also: tuple[type[BaseException], ...] = ()) -> Iterator[None]:
    """Turn a user error raised in the block into one line on stderr and exit status 1."""
    try:
        yield
    except user_error_types(*also) as err:
        if debug_requested():
            raise
        fail(prog, str(err) or type(err).__name__)


def _hydra_message(err: BaseException) -> str:
    # Hydra's message says which override failed; the first line of its cause (OmegaConf) says why.
    # A missing config group option lists the options, then Hydra's search path: not that part.
    message = one_line(str(err).split("Config search path:")[0])
    override = getattr(err, "override", None)  # a parse error names its override only here
    if override:
        message = f"{override}: {message}"
    cause = err.__cause__
    if cause is not None and str(cause).strip():
        message += f": {str(cause).strip().splitlines()[0]}"
    return message


def run_hydra(hydra_main: Callable[[], Any], prog: str) -> None:
    """Call ``hydra_main`` (a ``@hydra.main`` function) so that a command line Hydra cannot compose
    prints one line and exits with status 2.

    Hydra prints such errors over several lines itself unless ``HYDRA_FULL_ERROR=1``, when it
    re-raises them: so that is set for the call, and they are formatted here. A bug raised by the
    task function then propagates with its full traceback.
    """
    global _forced_by_us
    if debug_requested():
        hydra_main()
        return
    # here, not at the top: the argparse entry points (scenario check) start without hydra
    from hydra.errors import ConfigCompositionException, MissingConfigException, OverrideParseException

    previous = os.environ.get(DEBUG_ENV)
    os.environ[DEBUG_ENV], _forced_by_us = "1", True
    try:
        hydra_main()
    except (ConfigCompositionException, MissingConfigException, OverrideParseException) as err:
        fail(prog, _hydra_message(err), status=2)
    finally:
        _forced_by_us = False
        if previous is None:
            os.environ.pop(DEBUG_ENV, None)
        else:
            os.environ[DEBUG_ENV] = previous
