"""The error every scenario problem is reported as.

A module of its own so that the schema and the free-water geometry it validates with
(``usv_torchrl.scenario.free_water``, which raises :class:`NoPathError`, a subclass) can both
import it at the top without importing each other.
"""

from __future__ import annotations

__all__ = ["ScenarioError"]


class ScenarioError(ValueError):
    """An invalid scenario. ``str(err)`` reads ``"<source>: <field>: <problem>"``.

    ``source`` (the file, or ``"<dict>"``), ``field`` (e.g. ``"obstacles[3].circle.radius"``,
    or None for problems with the file as a whole) and ``problem`` are kept as attributes so
    that callers can re-format the message.
    """

    def __init__(self, problem: str, source: str | None = None, field: str | None = None):
        self.problem = problem
        self.source = source
        self.field = field
        parts = [p for p in (source, field) if p]
        super().__init__(": ".join([*parts, problem]))
