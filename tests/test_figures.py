"""Every figure function writes a non-empty PNG (map drawn by a stub)."""

from __future__ import annotations

import importlib.util
from types import SimpleNamespace

import numpy as np
import pytest

from usv_torchrl.evaluation import bidirectional_path
from usv_torchrl.plotting import (
    figures,
    plot_path_on_map,
    plot_return_curve,
    plot_return_curves,
    plot_steering_and_distance,
    plot_xy_per_step,
)

PNG = b"\x89PNG\r\n\x1a\n"

T = np.linspace(0.0, 1.0, 40)
PATH = np.stack([20.0 * T, 20.0 * T + 3.0 * np.sin(np.pi * T)], axis=1)


def assert_png(path):
    data = path.read_bytes()
    assert len(data) > 1000 and data.startswith(PNG)


class StubDrawer:
    def __init__(self):
        self.calls = []

    def __call__(self, ax, scenario, show_reference=True):
        self.calls.append((scenario, show_reference))
        ax.set_xlim(0, 20)
        ax.set_ylim(0, 20)
        ax.plot([0.0], [0.0], "o", label="start")


def test_plot_path_on_map_overlays_paths(tmp_path):
    draw = StubDrawer()
    scen = object()
    jp = bidirectional_path(PATH[:25], PATH[:20:-1], PATH[-1], 1.5, False, False)
    out = plot_path_on_map(
        scen,
        {"improved DDPG": jp, "DDPG": PATH + [0.0, 1.0], "missing": None},
        tmp_path / "fig" / "path.png",
        title="Fig. 9",
        draw_map=draw,
    )
    assert out == tmp_path / "fig" / "path.png"
    assert_png(out)
    assert draw.calls == [(scen, True)]


def test_plot_path_on_map_fallback_drawer(tmp_path):
    scen = SimpleNamespace(
        size=(20.0, 20.0), start=(0.0, 0.0), goal=(20.0, 20.0),
        obstacles=(
            SimpleNamespace(center=(8.0, 10.0), radius=2.0),
            SimpleNamespace(min=(12.0, 2.0), max=(15.0, 6.0)),
            SimpleNamespace(vertices=((3.0, 12.0), (6.0, 12.0), (4.5, 16.0))),
        ),
    )
    out = plot_path_on_map(scen, PATH, tmp_path / "fallback.png",
                           draw_map=figures._fallback_draw_map)
    assert_png(out)


@pytest.mark.skipif(
    importlib.util.find_spec("usv_torchrl.scenario.render") is None,
    reason="usv_torchrl.scenario.render not written yet",
)
def test_plot_path_on_map_real_renderer(tmp_path):
    from usv_torchrl.scenario import Circle, Scenario

    try:
        scen = Scenario(size=(20.0, 20.0), start=(1.0, 1.0), goal=(19.0, 19.0),
                        obstacles=(Circle(center=(10.0, 10.0), radius=2.0),))
    except Exception as err:  # the schema is another module's; only the figure is tested here
        pytest.skip(f"cannot build a Scenario: {err}")
    assert_png(plot_path_on_map(scen, {"path": PATH}, tmp_path / "real.png",
                                show_reference=False))


def test_plot_return_curve(tmp_path):
    rng = np.random.default_rng(0)
    r = np.minimum(np.arange(300) / 100.0, 1.0) * 100 + rng.normal(0, 5, 300)
    out = plot_return_curve(np.arange(300), r, tmp_path / "ret.png", window=50,
                            bands=(r - 5, r + 5),
                            vlines={"converged": 120, "solved": None})
    assert_png(out)
    assert_png(plot_return_curve(None, r[:10], tmp_path / "short.png", window=50))


def test_plot_return_curves(tmp_path):
    rng = np.random.default_rng(1)
    curves = {
        "improved": [rng.normal(0, 1, 200).cumsum() for _ in range(3)],
        "baseline": [rng.normal(0, 1, 180), rng.normal(0, 1, 200)],  # cut to 180
        "single": [rng.normal(0, 1, 150)],
        "empty": [],
    }
    assert_png(plot_return_curves(curves, tmp_path / "curves.png", window=20, title="Fig. 14"))


def test_plot_steering_and_distance(tmp_path):
    assert_png(plot_steering_and_distance(PATH, tmp_path / "steer.png"))
    assert_png(plot_steering_and_distance({"a": PATH, "b": PATH[::2]}, tmp_path / "steer2.png",
                                          initial_heading=0.0))


def test_plot_xy_per_step(tmp_path):
    assert_png(plot_xy_per_step(PATH, tmp_path / "xy.png", title="Fig. 11"))
    assert_png(plot_xy_per_step({"a": PATH, "b": PATH[::3]}, tmp_path / "xy2.png"))


def test_bad_path_shape_raises(tmp_path):
    with pytest.raises(ValueError):
        plot_xy_per_step(np.zeros((5, 3)), tmp_path / "bad.png")
