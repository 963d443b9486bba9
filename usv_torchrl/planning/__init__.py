"""Classical planners. ``shortest_path`` is the reference (physical limit) for every map."""

from usv_torchrl.planning.shortest_path import (
    CLEARANCE_TOL,
    NoPathError,
    free_water,
    obstacle_geometries,
    path_exists,
    shortest_path,
)
from usv_torchrl.planning.potential_field import PotentialFieldPolicy  # noqa: F401  (APF baseline)
from usv_torchrl.planning.route import Routes, planned_path, planned_paths

__all__ = [
    "CLEARANCE_TOL",
    "NoPathError",
    "Routes",
    "free_water",
    "obstacle_geometries",
    "path_exists",
    "planned_path",
    "planned_paths",
    "shortest_path",
]
