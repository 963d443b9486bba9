"""Figures: planned paths on the map, return curves, per-step path series (matplotlib, PNG)."""

from usv_torchrl.plotting.contact_sheet import plot_contact_sheet
from usv_torchrl.plotting.figures import (
    plot_path_on_map,
    plot_return_curve,
    plot_return_curves,
    plot_steering_and_distance,
    plot_xy_per_step,
)

__all__ = [
    "plot_contact_sheet",
    "plot_path_on_map",
    "plot_return_curve",
    "plot_return_curves",
    "plot_steering_and_distance",
    "plot_xy_per_step",
]
