"""Evaluation: the bidirectional planned path, path metrics and convergence metrics.

The names below are pure numpy (no torch import). Definitions of every metric: docs/metrics.md.
"""

from usv_torchrl.evaluation.convergence import (
    as_columns,
    convergence_episode,
    convergence_report,
    final_level,
    moving_average,
    read_episode_csv,
    solved_episode,
    write_episode_csv,
)
from usv_torchrl.evaluation.paths import (
    PATH_MODES,
    HeadingSeries,
    JoinedPath,
    bidirectional_path,
    heading_series,
    json_float,
    path_clearance,
    path_metrics,
    segment_lengths,
    turning_angles,
)

__all__ = [
    "PATH_MODES",
    "HeadingSeries",
    "JoinedPath",
    "as_columns",
    "bidirectional_path",
    "convergence_episode",
    "convergence_report",
    "final_level",
    "heading_series",
    "json_float",
    "moving_average",
    "path_clearance",
    "path_metrics",
    "read_episode_csv",
    "segment_lengths",
    "solved_episode",
    "turning_angles",
    "write_episode_csv",
]
