"""Scenarios (maps): schema, validation, YAML I/O, the free water and a seeded generator.

The free-water geometry (:mod:`usv_torchrl.scenario.free_water`: obstacles grown for the
planner, ``path_exists``, ``NoPathError``) lives here because validation needs it; the planner
reads it too. Drawing lives in :mod:`usv_torchrl.scenario.render` (it draws the planner's
reference path, and matplotlib is slow to import, so it is imported on demand) and the CLI in
``python -m usv_torchrl.scenario``. ``traffic`` adds seeded random vessels by COLREG encounter.
"""

from usv_torchrl.scenario.errors import ScenarioError
from usv_torchrl.scenario.free_water import NoPathError
from usv_torchrl.scenario.generator import GenerationError, random_scenario, random_scenarios
from usv_torchrl.scenario.schema import (
    MAX_COORDINATE,
    OBSTACLE_KINDS,
    VESSEL_BEHAVIOURS,
    Circle,
    Current,
    MapSource,
    Obstacle,
    Polygon,
    Rect,
    Scenario,
    Vessel,
    Vortex,
)
from usv_torchrl.scenario.traffic import ENCOUNTER_KINDS, random_traffic

__all__ = [
    "ENCOUNTER_KINDS",
    "MAX_COORDINATE",
    "OBSTACLE_KINDS",
    "VESSEL_BEHAVIOURS",
    "Circle",
    "Current",
    "GenerationError",
    "MapSource",
    "NoPathError",
    "Obstacle",
    "Polygon",
    "Rect",
    "Scenario",
    "ScenarioError",
    "Vessel",
    "Vortex",
    "random_scenario",
    "random_scenarios",
    "random_traffic",
]
