"""Pure geometry on a map: the reference shortest path and the routes built from it.

``shortest_path`` is the reference (physical limit) for every map. Routes (planned paths on the
grown map, as batched torch queries) live in :mod:`usv_torchrl.planning.route`; they are not
imported here, so the planner alone (``python -m usv_torchrl.scenario check``) starts without
torch. The free-water geometry both read is ``usv_torchrl.scenario.free_water``.
"""

from usv_torchrl.planning.shortest_path import shortest_path

__all__ = ["shortest_path"]
