"""Scenarios (maps): schema, validation, YAML I/O and a seeded generator.

Drawing lives in :mod:`usv_torchrl.scenario.render` (imported on demand: matplotlib is slow
to import) and the CLI in ``python -m usv_torchrl.scenario``.
"""

from usv_torchrl.scenario.generator import GenerationError, random_scenario, random_scenarios
from usv_torchrl.scenario.schema import (
    OBSTACLE_KINDS,
    Circle,
    Obstacle,
    Polygon,
    Rect,
    Scenario,
    ScenarioError,
)

__all__ = [
    "OBSTACLE_KINDS",
    "Circle",
    "GenerationError",
    "Obstacle",
    "Polygon",
    "Rect",
    "Scenario",
    "ScenarioError",
    "random_scenario",
    "random_scenarios",
]
