"""Batched obstacle geometry (``usv_torchrl.envs.geometry``) against shapely and hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
import torch
from shapely.geometry import Point
from shapely.geometry import Polygon as ShapelyPolygon

from usv_torchrl.envs.geometry import ObstacleTensors, dot2, point_segment_distance, segment_segment_distance
from usv_torchrl.scenario import Circle, Polygon, Rect, Scenario

F64 = torch.float64


CIRCLE = Circle((3.0, 4.0), 1.5)
RECT = Rect((6.0, 1.0), (9.0, 2.0))
TRIANGLE_CCW = Polygon(((12.0, 1.0), (15.0, 1.0), (13.0, 4.0)))
TRIANGLE_CW = Polygon(tuple(reversed(TRIANGLE_CCW.vertices)))
# A non-convex "U" (opening upwards): the notch [3, 5] x [8, 11] is water.
U_SHAPE = Polygon(((2.0, 7.0), (6.0, 7.0), (6.0, 11.0), (5.0, 11.0), (5.0, 8.0), (3.0, 8.0), (3.0, 11.0), (2.0, 11.0)))
U_SHAPE_CW = Polygon(tuple(reversed(U_SHAPE.vertices)))


def scenario(*obstacles, safety_radius=0.0, size=(20.0, 20.0)):
    # Built directly (not validated): the geometry does not care about start/goal.
    return Scenario(size=size, start=(0.0, 0.0), goal=(19.0, 19.0), obstacles=obstacles, safety_radius=safety_radius)


def shapely_geom(o):
    if isinstance(o, Rect):
        return shapely.box(*o.min, *o.max)
    if isinstance(o, Polygon):
        return ShapelyPolygon(o.vertices)
    raise TypeError(o)


def reference_sd(o, p) -> float:
    """Exact signed distance: analytic for a circle, shapely for the others."""
    if isinstance(o, Circle):
        return math.dist(p, o.center) - o.radius
    g = shapely_geom(o)
    pt = Point(p)
    return -g.exterior.distance(pt) if g.contains(pt) else pt.distance(g)


def boundary_distance(o, q) -> float:
    """Distance from ``q`` to the boundary (surface) of ``o``."""
    if isinstance(o, Circle):
        return abs(math.dist(q, o.center) - o.radius)
    return shapely_geom(o).exterior.distance(Point(q))


def probe_points(o) -> list[tuple[float, float]]:
    """Points inside, outside, on an edge and at a vertex of ``o``, plus a jittered cloud around it."""
    if isinstance(o, Circle):
        (cx, cy), r = o.center, o.radius
        # (the exact centre has no unique nearest point; 1e-3 off it does)
        pts = [(cx + 1e-3, cy), (cx + 0.3, cy - 0.2), (cx + r, cy), (cx, cy - r), (cx + r + 2.0, cy + 1.0),
               (cx - 0.9 * r, cy)]
        lo, hi = (cx - r - 2, cy - r - 2), (cx + r + 2, cy + r + 2)
    else:
        g = shapely_geom(o)
        verts = list(g.exterior.coords)[:-1]
        (x0, y0), (x1, y1) = verts[0], verts[1]
        pts = [tuple(v) for v in verts]  # every vertex
        pts += [((x0 + x1) / 2, (y0 + y1) / 2)]  # an edge midpoint
        c = g.representative_point()
        pts += [(c.x, c.y)]  # inside
        pts += [(verts[0][0] - 1.3, verts[0][1] - 0.7)]  # outside, nearest to a vertex
        minx, miny, maxx, maxy = g.bounds
        lo, hi = (minx - 2, miny - 2), (maxx + 2, maxy + 2)
    rng = np.random.default_rng(0)
    cloud = rng.uniform(lo, hi, size=(200, 2))
    return pts + [tuple(map(float, q)) for q in cloud]


OBSTACLES = {
    "circle": CIRCLE,
    "rect": RECT,
    "triangle_ccw": TRIANGLE_CCW,
    "triangle_cw": TRIANGLE_CW,
    "u_shape_ccw": U_SHAPE,
    "u_shape_cw": U_SHAPE_CW,
}


# ----------------------------------------------------------------------------------------------
# signed distance
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", list(OBSTACLES))
@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_signed_distance_matches_reference(kind, dtype):
    o = OBSTACLES[kind]
    obs = ObstacleTensors.from_scenarios([scenario(o)], dtype=dtype)
    pts = probe_points(o)
    sd = obs.signed_distance(torch.tensor(pts, dtype=dtype))
    assert sd.shape == (len(pts), 1)
    ref = torch.tensor([reference_sd(o, p) for p in pts], dtype=F64)
    tol = 1e-9 if dtype == torch.float64 else 2e-5
    torch.testing.assert_close(sd[:, 0].double(), ref, rtol=0, atol=tol)


def test_signed_distance_hand_values():
    obs = ObstacleTensors.from_scenarios([scenario(CIRCLE, RECT, TRIANGLE_CCW)], dtype=F64)
    pts = torch.tensor(
        [
            [3.0, 4.0],  # circle centre: -r
            [6.0, 4.0],  # 3 from the centre: 1.5 outside the circle
            [7.5, 1.5],  # rect centre: -0.5 (half height)
            [9.0, 2.0],  # rect vertex: 0
            [7.0, 1.0],  # on the rect's bottom edge: 0
            [10.0, 5.0],  # rect corner (9, 2) at distance sqrt(1 + 9)
        ],
        dtype=F64,
    )
    sd = obs.signed_distance(pts)
    assert sd[0, 0] == pytest.approx(-1.5)
    assert sd[1, 0] == pytest.approx(1.5)
    assert sd[2, 1] == pytest.approx(-0.5)
    assert sd[3, 1] == pytest.approx(0.0, abs=1e-12)
    assert sd[4, 1] == pytest.approx(0.0, abs=1e-12)
    assert sd[5, 1] == pytest.approx(math.sqrt(10.0))
    # On an edge or a vertex the distance is exactly zero.
    assert sd[3, 1].item() == 0.0 and sd[4, 1].item() == 0.0


@pytest.mark.parametrize("kind", list(OBSTACLES))
def test_signed_distance_with_safety_radius(kind):
    o = OBSTACLES[kind]
    plain = ObstacleTensors.from_scenarios([scenario(o)], dtype=F64)
    inflated = ObstacleTensors.from_scenarios([scenario(o, safety_radius=0.35)], dtype=F64)
    p = torch.tensor(probe_points(o), dtype=F64)
    torch.testing.assert_close(inflated.signed_distance(p), plain.signed_distance(p) - 0.35, rtol=0, atol=1e-12)


def test_empty_map_has_no_columns():
    obs = ObstacleTensors.from_scenarios([scenario()])
    assert obs.n_obstacles == 0
    assert obs.signed_distance(torch.zeros(3, 2)).shape == (3, 0)


# ----------------------------------------------------------------------------------------------
# nearest offsets
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", list(OBSTACLES))
def test_nearest_offsets_land_on_the_surface(kind):
    o = OBSTACLES[kind]
    obs = ObstacleTensors.from_scenarios([scenario(o)], dtype=F64)
    p = torch.tensor(probe_points(o), dtype=F64)
    sd = obs.signed_distance(p)
    idx = torch.zeros(len(p), 1, dtype=torch.long)
    off = obs.nearest_offsets(p, idx, sd)
    assert off.shape == (len(p), 1, 2)
    q = (p + off[:, 0]).tolist()
    for pi, qi, s, oi in zip(p.tolist(), q, sd[:, 0].tolist(), off[:, 0]):
        assert boundary_distance(o, qi) == pytest.approx(0.0, abs=1e-9), (pi, qi)
        # The nearest surface point is |sd| away, inside or outside.
        assert oi.norm().item() == pytest.approx(abs(s), abs=1e-9), (pi, qi)


@pytest.mark.parametrize("kind", ["circle", "rect", "triangle_ccw", "u_shape_cw"])
def test_nearest_offsets_with_safety_radius(kind):
    o = OBSTACLES[kind]
    r = 0.4
    obs = ObstacleTensors.from_scenarios([scenario(o, safety_radius=r)], dtype=F64)
    pts = [pt for pt in probe_points(o) if reference_sd(o, pt) > r + 1e-6]  # outside the inflated surface
    p = torch.tensor(pts, dtype=F64)
    sd = obs.signed_distance(p)
    off = obs.nearest_offsets(p, torch.zeros(len(p), 1, dtype=torch.long), sd)[:, 0]
    torch.testing.assert_close(off.norm(dim=-1), sd[:, 0], rtol=0, atol=1e-9)
    # p + offset lies on the inflated surface: exactly r from the obstacle itself.
    for qi in (p + off).tolist():
        assert reference_sd(o, qi) == pytest.approx(r, abs=1e-9)


def test_nearest_offsets_hand_values_and_mixed_kinds():
    obs = ObstacleTensors.from_scenarios([scenario(CIRCLE, RECT, TRIANGLE_CCW)], dtype=F64)
    p = torch.tensor([[3.0, 7.0], [7.0, 0.0], [7.4, 1.5]], dtype=F64)
    # Obstacle order: circle (0), rect (1), triangle (2); query several per point, in any order.
    idx = torch.tensor([[0, 1], [1, 2], [1, 0]])
    off = obs.nearest_offsets(p, idx, obs.signed_distance(p).gather(1, idx))
    torch.testing.assert_close(off[0, 0], torch.tensor([0.0, -1.5], dtype=F64))  # to (3, 5.5)
    torch.testing.assert_close(off[0, 1], torch.tensor([3.0, -5.0], dtype=F64))  # to the rect corner (6, 2)
    torch.testing.assert_close(off[1, 0], torch.tensor([0.0, 1.0], dtype=F64))  # to the bottom edge
    torch.testing.assert_close(off[1, 1], torch.tensor([5.0, 1.0], dtype=F64))  # to the triangle vertex (12, 1)
    torch.testing.assert_close(off[2, 0], torch.tensor([0.0, 0.5], dtype=F64))  # inside: out through the top edge


# ----------------------------------------------------------------------------------------------
# swept segments
# ----------------------------------------------------------------------------------------------


def swept(obs: ObstacleTensors, p0, p1) -> torch.Tensor:
    p0 = torch.as_tensor(p0, dtype=F64).reshape(-1, 2)
    p1 = torch.as_tensor(p1, dtype=F64).reshape(-1, 2)
    sd0, sd1 = obs.signed_distance(p0), obs.signed_distance(p1)
    return obs.swept_hits(p0, p1, sd0, sd1, (p1 - p0).norm(dim=-1))


def test_swept_hits_thin_wall_between_two_outside_points():
    wall = Rect((5.0, 0.0), (5.05, 10.0))
    obs = ObstacleTensors.from_scenarios([scenario(wall)], dtype=F64)
    p0, p1 = [[4.5, 5.0], [4.5, 5.0], [4.5, 11.0]], [[5.6, 5.0], [4.9, 5.0], [5.6, 11.0]]
    sd0, sd1 = obs.signed_distance(torch.tensor(p0, dtype=F64)), obs.signed_distance(torch.tensor(p1, dtype=F64))
    assert (sd0 > 0).all() and (sd1 > 0).all()  # both ends in the water
    assert swept(obs, p0, p1).tolist() == [True, False, False]


def test_swept_hits_clipped_corner_and_near_miss():
    box = Rect((0.0, 0.0), (1.0, 1.0))
    obs = ObstacleTensors.from_scenarios([scenario(box)], dtype=F64)
    # x + y = 1.9 cuts the corner (1, 1); x + y = 2.1 passes it at 0.1 / sqrt(2).
    hits = swept(obs, [[0.6, 1.3], [0.8, 1.3]], [[1.3, 0.6], [1.3, 0.8]])
    assert hits.tolist() == [True, False]


@pytest.mark.parametrize("o", [CIRCLE, TRIANGLE_CW, U_SHAPE])
def test_swept_hits_other_kinds(o):
    obs = ObstacleTensors.from_scenarios([scenario(o)], dtype=F64)
    if isinstance(o, Circle):
        # Through the disk (ends outside) vs a chord line passing 0.05 outside it.
        p0, p1 = [[1.0, 4.0], [1.0, 5.55]], [[5.0, 4.0], [5.0, 5.55]]
        expected = [True, False]
    elif o is TRIANGLE_CW:
        p0, p1 = [[13.0, 0.5], [11.0, 0.9]], [[13.0, 4.5], [16.0, 0.9]]
        expected = [True, False]
    else:
        # Across an arm of the U vs straight down the notch (water) without touching it.
        p0, p1 = [[1.5, 10.0], [4.0, 12.0]], [[3.5, 10.0], [4.0, 8.5]]
        expected = [True, False]
    assert swept(obs, p0, p1).tolist() == expected
    geom = Point(o.center).buffer(o.radius, 256) if isinstance(o, Circle) else shapely_geom(o)
    for a, b, e in zip(p0, p1, expected):
        assert shapely.LineString([a, b]).intersects(geom) == e


def test_swept_hits_touching_counts():
    box = Rect((0.0, 0.0), (1.0, 1.0))
    obs = ObstacleTensors.from_scenarios([scenario(box)], dtype=F64)
    # Along the top edge at distance exactly 0, ends outside; through the corner point only;
    # ending exactly on an edge.
    p0 = [[-0.5, 1.0], [0.5, 1.5], [0.5, 2.0]]
    p1 = [[1.5, 1.0], [1.5, 0.5], [0.5, 1.0]]
    assert swept(obs, p0, p1).tolist() == [True, True, True]
    # With a safety radius the inflated obstacle is touched at exactly that distance.
    inflated = ObstacleTensors.from_scenarios([scenario(box, safety_radius=0.25)], dtype=F64)
    assert swept(inflated, [[-1.0, 1.25], [-1.0, 1.3]], [[2.0, 1.25], [2.0, 1.3]]).tolist() == [True, False]


def test_swept_hits_end_hit_argument_is_used():
    box = Rect((0.0, 0.0), (1.0, 1.0))
    obs = ObstacleTensors.from_scenarios([scenario(box)], dtype=F64)
    p0 = torch.tensor([[5.0, 5.0]], dtype=F64)
    p1 = torch.tensor([[6.0, 5.0]], dtype=F64)
    sd0, sd1 = obs.signed_distance(p0), obs.signed_distance(p1)
    assert obs.swept_hits(p0, p1, sd0, sd1, torch.ones(1, dtype=F64)).tolist() == [False]
    assert obs.swept_hits(p0, p1, sd0, sd1, torch.ones(1, dtype=F64), end_hit=torch.tensor([True])).tolist() == [True]


def test_segment_helpers():
    a, b = torch.tensor([0.0, 0.0]), torch.tensor([2.0, 0.0])
    assert point_segment_distance(torch.tensor([1.0, 3.0]), a, b).item() == pytest.approx(3.0)
    assert point_segment_distance(torch.tensor([5.0, 4.0]), a, b).item() == pytest.approx(5.0)
    assert point_segment_distance(torch.tensor([1.0, 1.0]), a, a).item() == pytest.approx(math.sqrt(2))
    p0, p1 = torch.tensor([1.0, -1.0]), torch.tensor([1.0, 1.0])
    assert segment_segment_distance(p0, p1, a, b).item() == 0.0  # crossing
    assert segment_segment_distance(p0 + 3, p1 + 3, a, b).item() == pytest.approx(math.hypot(2, 2))
    assert segment_segment_distance(torch.tensor([0.5, 0.0]), torch.tensor([3.0, 0.0]), a, b).item() == 0.0  # overlap


# ----------------------------------------------------------------------------------------------
# several maps: padding, index_maps, assign_rows
# ----------------------------------------------------------------------------------------------

MAP_A = scenario(CIRCLE, RECT, Rect((1.0, 10.0), (2.0, 12.0)))
MAP_B = scenario(TRIANGLE_CCW, safety_radius=0.2)


def test_padded_multi_map_rows():
    obs = ObstacleTensors.from_scenarios([MAP_A, MAP_B], dtype=F64)
    assert obs.n_maps == 2
    assert (obs.n_circles, obs.n_rects, obs.n_polygons) == (1, 2, 1)
    assert obs.valid.tolist() == [[True, True, True, False], [False, False, False, True]]
    assert obs.has_padding
    p = torch.tensor([[8.0, 6.0], [13.5, 0.0]], dtype=F64)  # one point per map (B == N)
    sd = obs.signed_distance(p)
    assert sd.shape == (2, 4)
    assert math.isinf(sd[0, 3]) and sd[0, 3] > 0
    assert torch.isinf(sd[1, :3]).all() and (sd[1, :3] > 0).all()
    expected_a = [reference_sd(o, (8.0, 6.0)) for o in MAP_A.obstacles]
    torch.testing.assert_close(sd[0, :3], torch.tensor(expected_a, dtype=F64), rtol=0, atol=1e-12)
    assert sd[1, 3].item() == pytest.approx(1.0 - 0.2)  # below the triangle's bottom edge y = 1, minus safety

    # The swept test ignores padding and uses each row's own map.
    p0 = torch.tensor([[8.0, 6.0], [13.5, 0.0]], dtype=F64)
    p1 = torch.tensor([[13.0, 6.0], [13.5, 2.0]], dtype=F64)
    hits = obs.swept_hits(p0, p1, obs.signed_distance(p0), obs.signed_distance(p1), (p1 - p0).norm(dim=-1))
    assert hits.tolist() == [False, True]
    # nearest_offsets per row (row 1's safety radius applies only to row 1).
    idx = torch.tensor([[1], [3]])
    off = obs.nearest_offsets(p0, idx, sd.gather(1, idx))
    torch.testing.assert_close(off[:, 0], torch.tensor([[0.0, -4.0], [0.0, 0.8]], dtype=F64))


def test_index_maps_and_assign_rows_round_trip():
    both = ObstacleTensors.from_scenarios([MAP_A, MAP_B], dtype=F64)
    p = torch.tensor([[8.0, 6.0], [13.5, 0.0]], dtype=F64)
    swapped = both.index_maps(torch.tensor([1, 0]))
    torch.testing.assert_close(swapped.signed_distance(p.flip(0)), both.signed_distance(p).flip(0))
    again = swapped.index_maps(torch.tensor([1, 0]))
    torch.testing.assert_close(again.signed_distance(p), both.signed_distance(p))

    sizes = both.padded_sizes()
    target = ObstacleTensors.from_scenarios([MAP_A, MAP_A], dtype=F64, pad_to=sizes)
    target.assign_rows(torch.tensor([1]), ObstacleTensors.from_scenarios([MAP_B], dtype=F64, pad_to=sizes))
    for name in ("circle_center", "circle_radius", "rect_center", "rect_half", "poly_a", "poly_b", "valid",
                 "edge_a", "edge_b", "edge_radius", "safety_radius"):
        assert torch.equal(getattr(target, name), getattr(both, name)), name
    torch.testing.assert_close(target.signed_distance(p), both.signed_distance(p))
    # The cached safety flag follows the new row.
    assert target._has_safety

    with pytest.raises(ValueError):
        ObstacleTensors.from_scenarios([MAP_A], pad_to=(0, 0, 0, 3))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_dot2_is_the_summed_product_bit_for_bit(dtype):
    g = torch.Generator().manual_seed(0)
    a = torch.randn(512, 8, 2, generator=g, dtype=dtype) * torch.logspace(-4, 4, 8, dtype=dtype).view(8, 1)
    b = torch.randn(512, 1, 2, generator=g, dtype=dtype)  # broadcast, as the VO planner's rate
    assert torch.equal(dot2(a, b), (a * b).sum(-1))
    assert torch.equal(dot2(a, a), (a * a).sum(-1))
    assert dot2(torch.tensor([3.0, 4.0]), torch.tensor([3.0, 4.0])).item() == 25.0
