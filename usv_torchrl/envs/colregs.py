"""COLREG encounter classification (rules 13-15) from two angles, batched.

Pure geometry: what the rules make of an encounter at one instant, from the relative bearing of
the other vessel and the course difference. The metrics and rewards that will use it (issue #13:
classification when an encounter begins, compliance, near misses) are not here yet.

Angles are in degrees in the simulator's convention, counter-clockwise positive (a positive
relative bearing is to **port**, a negative one to starboard):

* ``relative_bearing``: direction of the other vessel seen from one's own bow, wrapped to [-180, 180).
* ``course_difference``: the other's course minus one's own, wrapped to [-180, 180).

From the two follows the bearing of oneself seen from the other's bow,
``aspect = wrap(relative_bearing + 180 - course_difference)``. The roles, first match wins:

1. ``OVERTAKING`` (rule 13, give way): one comes up from more than 22.5 deg abaft the other's beam
   (``|aspect| > 112.5``) with the other forward of one's own beam (``|relative_bearing| < 90``).
   Rule 13 applies notwithstanding the crossing rule, so it is checked before it.
2. ``OVERTAKEN`` (rule 13 seen from the other side; stand on, rule 17): the other comes up from
   more than 22.5 deg abaft one's beam (``|relative_bearing| > 112.5``), forward of its own beam
   (``|aspect| < 90``).
3. ``HEAD_ON`` (rule 14, both alter to starboard): each sees the other ahead within
   ``HEAD_ON_TOLERANCE`` (6 deg): ``|relative_bearing| <= 6`` and ``|aspect| <= 6``, i.e. courses
   within 6 deg of reciprocal along the line of sight.
4. ``CROSSING_GIVE_WAY`` (rule 15): the other is on one's starboard side,
   ``-112.5 <= relative_bearing <= 0`` (dead ahead counts as starboard: in doubt, give way).
5. ``CROSSING_STAND_ON`` (rules 15 and 17): the other is on one's port side,
   ``0 < relative_bearing <= 112.5``.
6. ``NONE``: the other is abaft one's beam and not coming up on it (the two draw apart).

The classification does not ask whether a risk of collision exists (CPA / TCPA,
``usv_torchrl.envs.vessels.closest_approach``): a caller classifies the encounters that have one.
"""

from __future__ import annotations

from enum import IntEnum

import torch

#: More than 22.5 deg abaft the beam: the sector of the stern light (rule 21), 135 deg wide.
ABAFT_BEAM = 112.5
BEAM = 90.0
#: Rule 14's "ahead or nearly ahead": the masthead lights in line or nearly so.
HEAD_ON_TOLERANCE = 6.0


class Encounter(IntEnum):
    """One's own role in an encounter (the values are stable: they are stored in tensors)."""

    NONE = 0
    HEAD_ON = 1
    OVERTAKING = 2
    OVERTAKEN = 3
    CROSSING_GIVE_WAY = 4
    CROSSING_STAND_ON = 5


def wrap_degrees(angle: torch.Tensor) -> torch.Tensor:
    """Wrap to [-180, 180)."""
    return torch.remainder(angle + 180.0, 360.0) - 180.0


def encounter_angles(
    own_position: torch.Tensor, own_course: torch.Tensor, other_position: torch.Tensor, other_course: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """``(relative_bearing, course_difference)`` in degrees from positions ``[..., 2]`` and courses
    (world angles in radians, counter-clockwise from +x) ``[...]``, broadcast."""
    offset = other_position - own_position
    line_of_sight = torch.atan2(offset[..., 1], offset[..., 0])
    return (wrap_degrees(torch.rad2deg(line_of_sight - own_course)),
            wrap_degrees(torch.rad2deg(other_course - own_course)))


def classify_encounter(relative_bearing: torch.Tensor, course_difference: torch.Tensor) -> torch.Tensor:
    """One's role (``Encounter`` values, int64) in each encounter; angles in degrees, broadcast."""
    bearing = wrap_degrees(torch.as_tensor(relative_bearing))
    aspect = wrap_degrees(bearing + 180.0 - torch.as_tensor(course_difference))
    b, a = bearing.abs(), aspect.abs()
    role = torch.full(torch.broadcast_shapes(b.shape, a.shape), int(Encounter.NONE), dtype=torch.long,
                      device=b.device)
    # filled from the last rule to the first, so that the first matching rule is the one left
    role = torch.where((bearing > 0) & (bearing <= ABAFT_BEAM), int(Encounter.CROSSING_STAND_ON), role)
    role = torch.where((bearing <= 0) & (bearing >= -ABAFT_BEAM), int(Encounter.CROSSING_GIVE_WAY), role)
    role = torch.where((b <= HEAD_ON_TOLERANCE) & (a <= HEAD_ON_TOLERANCE), int(Encounter.HEAD_ON), role)
    role = torch.where((b > ABAFT_BEAM) & (a < BEAM), int(Encounter.OVERTAKEN), role)
    role = torch.where((a > ABAFT_BEAM) & (b < BEAM), int(Encounter.OVERTAKING), role)
    return role
