"""Batched obstacle geometry: signed distances, nearest surface points and swept-segment hits.

Every obstacle of a batch of maps lives in padded tensors with a leading map dimension ``B``
(``B == 1`` when all boats share one map, ``B == N`` when every boat has its own), so one call
evaluates all boats against all obstacles with no Python loop over either.

The hot path (``signed_distance``) uses a closed form per kind: circles and axis-aligned
rectangles are a handful of element-wise ops, general polygons go through their edges. The
swept test (``swept_hits``) is exact but only runs on the few (boat, obstacle) pairs that the
1-Lipschitz bound of the signed distance cannot rule out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch

from usv_torchrl.scenario import Circle, Polygon, Rect, Scenario

_EPS = 1e-9


def dot2(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``(a * b).sum(-1)`` of 2-vectors (last dim 2, broadcast), bit for bit (two products, one
    addition, which commutes), in a third of the time: a sum over a last dimension of 2 is a
    reduction kernel, and on the env's ``[N, V, 2]`` or ``[N, M, E, 2]`` tensors it was among its
    costliest ops (BENCHMARKS.md, "Environment throughput")."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def point_segment_distance(p: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Distance from points ``p`` to segments ``[a, b]`` (broadcast over leading dims, last dim 2)."""
    ab = b - a
    ap = p - a
    t = (dot2(ap, ab) / dot2(ab, ab).clamp_min(_EPS)).clamp(0.0, 1.0)
    closest = a + t.unsqueeze(-1) * ab
    return (closest - p).norm(dim=-1)


def _cross(u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def segment_segment_distance(
    p0: torch.Tensor, p1: torch.Tensor, a: torch.Tensor, b: torch.Tensor
) -> torch.Tensor:
    """Distance between segments ``[p0, p1]`` and ``[a, b]`` (0 where they cross), broadcast.

    Degenerate segments (``a == b``) are points: the strict crossing test never fires for them
    and the four point-segment distances give the exact answer.
    """
    d1, d2 = p1 - p0, b - a
    o1 = _cross(d1, a - p0)
    o2 = _cross(d1, b - p0)
    o3 = _cross(d2, p0 - a)
    o4 = _cross(d2, p1 - a)
    crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
    dist = torch.minimum(
        torch.minimum(point_segment_distance(a, p0, p1), point_segment_distance(b, p0, p1)),
        torch.minimum(point_segment_distance(p0, a, b), point_segment_distance(p1, a, b)),
    )
    return torch.where(crossing, torch.zeros_like(dist), dist)


def _polygon_edges(vertices: Sequence[Sequence[float]], n_edges: int) -> list[list[list[float]]]:
    """Closed edge list ``[[a, b], ...]`` padded to ``n_edges`` with degenerate edges at vertex 0.

    A degenerate edge at a vertex is never closer than the real edges through that vertex and
    never counts as a crossing, so padding changes no distance and no inside test.
    """
    v = [list(map(float, x)) for x in vertices]
    edges = [[v[i], v[(i + 1) % len(v)]] for i in range(len(v))]
    edges += [[v[0], v[0]]] * (n_edges - len(edges))
    return edges


@dataclass
class ObstacleTensors:
    """Padded obstacle tensors of ``B`` maps. Invalid (padding) entries have ``valid == False``.

    Index order along the obstacle axis ``M`` is circles, then rectangles, then polygons.
    """

    circle_center: torch.Tensor  # [B, Mc, 2]
    circle_radius: torch.Tensor  # [B, Mc]
    rect_center: torch.Tensor  # [B, Mr, 2]
    rect_half: torch.Tensor  # [B, Mr, 2]
    poly_a: torch.Tensor  # [B, Mp, E, 2] edge starts
    poly_b: torch.Tensor  # [B, Mp, E, 2] edge ends
    valid: torch.Tensor  # [B, M] bool
    # All kinds as "edges + radius" (a circle is one degenerate edge with its radius) for the swept test.
    edge_a: torch.Tensor  # [B, M, E', 2]
    edge_b: torch.Tensor  # [B, M, E', 2]
    edge_radius: torch.Tensor  # [B, M]
    safety_radius: torch.Tensor  # [B]
    has_padding: bool
    _safety_flag: bool | None = None
    _planes_cache: dict | None = None

    @property
    def n_maps(self) -> int:
        return self.valid.shape[0]

    @property
    def n_obstacles(self) -> int:
        return self.valid.shape[1]

    @property
    def n_circles(self) -> int:
        return self.circle_radius.shape[1]

    @property
    def n_rects(self) -> int:
        return self.rect_half.shape[1]

    @property
    def n_polygons(self) -> int:
        return self.poly_a.shape[1]

    @classmethod
    def from_scenarios(
        cls,
        scenarios: Sequence[Scenario],
        device: torch.device | str = "cpu",
        dtype: torch.dtype = torch.float32,
        pad_to: tuple[int, int, int, int] | None = None,
    ) -> "ObstacleTensors":
        """Pack the obstacles of ``scenarios`` (one row each) into padded tensors.

        ``pad_to=(circles, rects, polygons, vertices)`` fixes the padded sizes, so that maps
        packed separately can later be written into the same rows (``assign_rows``).
        """
        per_kind = [
            (
                [o for o in s.obstacles if isinstance(o, Circle)],
                [o for o in s.obstacles if isinstance(o, Rect)],
                [o for o in s.obstacles if isinstance(o, Polygon)],
            )
            for s in scenarios
        ]
        mc = max((len(c) for c, _, _ in per_kind), default=0)
        mr = max((len(r) for _, r, _ in per_kind), default=0)
        mp = max((len(p) for _, _, p in per_kind), default=0)
        nv = max((len(o.vertices) for _, _, ps in per_kind for o in ps), default=3)
        if pad_to is not None:
            if pad_to[0] < mc or pad_to[1] < mr or pad_to[2] < mp or pad_to[3] < nv:
                raise ValueError(f"pad_to={pad_to} is smaller than the maps need ({mc}, {mr}, {mp}, {nv})")
            mc, mr, mp, nv = pad_to
        m = mc + mr + mp
        ne = max(4, nv) if (mr or mp) else 1
        b = len(scenarios)
        far = 1.0e6  # padding lives far away; it is masked out anyway
        cc = [[[far, far]] * mc for _ in range(b)]
        cr = [[0.0] * mc for _ in range(b)]
        rc = [[[far, far]] * mr for _ in range(b)]
        rh = [[[0.0, 0.0]] * mr for _ in range(b)]
        pe = [[_polygon_edges([[far, far]] * 3, nv)] * mp for _ in range(b)]
        valid = [[False] * m for _ in range(b)]
        ue = [[_polygon_edges([[far, far]], ne)] * m for _ in range(b)]
        ur = [[0.0] * m for _ in range(b)]
        for i, (circles, rects, polys) in enumerate(per_kind):
            for j, o in enumerate(circles):
                cc[i][j] = list(map(float, o.center))
                cr[i][j] = float(o.radius)
                valid[i][j] = True
                ue[i][j] = _polygon_edges([o.center], ne)
                ur[i][j] = float(o.radius)
            for j, o in enumerate(rects):
                lo, hi = list(map(float, o.min)), list(map(float, o.max))
                rc[i][j] = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2]
                rh[i][j] = [(hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2]
                valid[i][mc + j] = True
                corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]]
                ue[i][mc + j] = _polygon_edges(corners, ne)
            for j, o in enumerate(polys):
                pe[i][j] = _polygon_edges(o.vertices, nv)
                valid[i][mc + mr + j] = True
                ue[i][mc + mr + j] = _polygon_edges(o.vertices, ne)

        def t(x, shape):
            return torch.tensor(x, dtype=dtype, device=device).reshape(shape)

        pe_t = t(pe, (b, mp, nv, 2, 2))
        ue_t = t(ue, (b, m, ne, 2, 2))
        valid_t = torch.tensor(valid, dtype=torch.bool, device=device).reshape(b, m)
        return cls(
            circle_center=t(cc, (b, mc, 2)),
            circle_radius=t(cr, (b, mc)),
            rect_center=t(rc, (b, mr, 2)),
            rect_half=t(rh, (b, mr, 2)),
            poly_a=pe_t[..., 0, :].contiguous(),
            poly_b=pe_t[..., 1, :].contiguous(),
            valid=valid_t,
            edge_a=ue_t[..., 0, :].contiguous(),
            edge_b=ue_t[..., 1, :].contiguous(),
            edge_radius=t(ur, (b, m)),
            safety_radius=t([float(s.safety_radius) for s in scenarios], (b,)),
            has_padding=bool((~valid_t).any()),
        )

    def padded_sizes(self) -> tuple[int, int, int, int]:
        return (self.n_circles, self.n_rects, self.n_polygons, self.poly_a.shape[2])

    def assign_rows(self, rows: torch.Tensor, other: "ObstacleTensors") -> None:
        """Overwrite maps ``rows`` (index tensor) with the maps of ``other`` (same padded sizes)."""
        for name in (
            "circle_center", "circle_radius", "rect_center", "rect_half", "poly_a", "poly_b",
            "valid", "edge_a", "edge_b", "edge_radius", "safety_radius",
        ):
            getattr(self, name)[rows] = getattr(other, name)
        self.has_padding = self.has_padding or other.has_padding
        self._safety_flag = None
        if self._planes_cache is not None:  # per-reset maps: only the new rows change
            for name, plane in other._planes.items():
                self._planes_cache[name][rows] = plane

    def index_maps(self, rows: torch.Tensor) -> "ObstacleTensors":
        """A new set holding the maps ``rows`` (gather along the map axis)."""
        kw = {
            name: getattr(self, name)[rows]
            for name in (
                "circle_center", "circle_radius", "rect_center", "rect_half", "poly_a", "poly_b",
                "valid", "edge_a", "edge_b", "edge_radius", "safety_radius",
            )
        }
        return ObstacleTensors(**kw, has_padding=self.has_padding)

    # ------------------------------------------------------------------ distances
    def signed_distance(self, p: torch.Tensor) -> torch.Tensor:
        """Signed clearance ``[N, M]`` of points ``p [N, 2]`` to every obstacle inflated by the safety radius.

        Negative inside; padding gets ``+inf``. Written axis by axis on ``[N, M]`` tensors
        (no ``[N, M, 2]`` intermediates): this is the hottest function of the simulator.
        """
        px, py = p[:, 0:1].contiguous(), p[:, 1:2].contiguous()
        pl = self._planes
        sds = []
        if self.n_circles:
            sds.append(torch.hypot(px - pl["circle_x"], py - pl["circle_y"]) - self.circle_radius)
        if self.n_rects:
            qx = (px - pl["rect_x"]).abs_().sub_(pl["half_x"])
            qy = (py - pl["rect_y"]).abs_().sub_(pl["half_y"])
            inner = torch.maximum(qx, qy).clamp_max_(0.0)
            sds.append(torch.hypot(qx.clamp_min_(0.0), qy.clamp_min_(0.0)).add_(inner))
        if self.n_polygons:
            sds.append(self._polygon_signed_distance(p)[0])
        if not sds:
            return p.new_zeros((p.shape[0], 0))
        sd = torch.cat(sds, dim=-1) if len(sds) > 1 else sds[0]
        if self._has_safety:
            sd = sd - self.safety_radius.unsqueeze(-1)
        if self.has_padding:
            sd = sd + self._padding_inf
        return sd

    @property
    def _planes(self) -> dict[str, torch.Tensor]:
        """The x and y components of the circle / rect tables as contiguous ``[B, M']`` tensors
        (element-wise ops on strided component views run several times slower)."""
        if self._planes_cache is None:
            tables = {"circle": self.circle_center, "rect": self.rect_center, "half": self.rect_half}
            self._planes_cache = {
                f"{name}_{axis}": table[..., i].clone(memory_format=torch.contiguous_format)
                for name, table in tables.items() for i, axis in enumerate("xy")
            }
        return self._planes_cache

    @property
    def _has_safety(self) -> bool:
        if self._safety_flag is None:
            self._safety_flag = bool((self.safety_radius != 0).any())
        return self._safety_flag

    @property
    def _padding_inf(self) -> torch.Tensor:
        return torch.where(self.valid, 0.0, float("inf"))

    def _gather(self, table: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """``table [B, M', ...]`` at obstacle indices ``idx [N, K]`` -> ``[N, K, ...]``."""
        if table.shape[0] == 1:
            return table[0][idx]
        rows = torch.arange(idx.shape[0], device=idx.device).unsqueeze(-1)
        return table[rows, idx]

    def nearest_offsets(self, p: torch.Tensor, idx: torch.Tensor, sd: torch.Tensor | None = None) -> torch.Tensor:
        """Vector ``[N, K, 2]`` from ``p [N, 2]`` to the nearest surface point of obstacles ``idx [N, K]``.

        Only the K selected obstacles are evaluated (the observation needs no more). With a safety
        radius the point lies on the inflated surface, along the same direction. ``sd`` (the
        inflated signed distances of those obstacles) is needed only then.
        """
        x, y = self.nearest_offsets_xy(p, idx.t().contiguous(), None if sd is None else sd.t().contiguous())
        return torch.stack((x.t(), y.t()), dim=-1)

    def _take(self, table: torch.Tensor, idx_t: torch.Tensor) -> torch.Tensor:
        """``table [B, M']`` at obstacle indices ``idx_t [K, N]`` (boat ``j``'s map: row ``j``, or 0) -> ``[K, N]``."""
        if table.shape[0] == 1:
            return table[0].take(idx_t)
        rows = torch.arange(idx_t.shape[1], device=idx_t.device) * table.shape[1]
        return table.reshape(-1).take(idx_t + rows)

    def nearest_offsets_xy(
        self, p: torch.Tensor, idx_t: torch.Tensor, sd_t: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """:meth:`nearest_offsets` with the slot axis first: ``idx_t [K, N]`` in, the x and y
        components ``[K, N]`` out (``sd_t [K, N]`` likewise).

        Boats are the innermost axis, so every element-wise op runs over long contiguous rows
        (an ``[N, K, 2]`` layout spends most of its time on inner loops of length 2 or K). The
        values are those of the same formulas, bit for bit.
        """
        mc, mr, mp = self.n_circles, self.n_rects, self.n_polygons
        px, py = p[:, 0].contiguous(), p[:, 1].contiguous()
        offs, kinds = [], []
        if mc:
            i = idx_t.clamp(max=mc - 1)
            dx = px - self._take(self._planes["circle_x"], i)
            dy = py - self._take(self._planes["circle_y"], i)
            n = torch.stack((dx, dy), -1).norm(dim=-1)
            r = self._take(self.circle_radius, i)
            nr, nc = n - r, n.clamp_min(_EPS)
            offs.append((-dx * nr / nc, -dy * nr / nc))
            kinds.append(idx_t < mc)
        if mr:
            i = (idx_t - mc).clamp(0, mr - 1)
            pl = self._planes
            hx, hy = self._take(pl["half_x"], i), self._take(pl["half_y"], i)
            dx = px - self._take(pl["rect_x"], i)
            dy = py - self._take(pl["rect_y"], i)
            qx, qy = dx.abs() - hx, dy.abs() - hy
            # Inside: the nearest point is on the edge of the least negative axis.
            axis_x = qx >= qy
            is_inside = torch.maximum(qx, qy) < 0
            ox = torch.where(is_inside, torch.where(axis_x, torch.where(dx >= 0, -qx, qx), 0.0), dx.clamp(-hx, hx) - dx)
            oy = torch.where(is_inside, torch.where(axis_x, 0.0, torch.where(dy >= 0, -qy, qy)), dy.clamp(-hy, hy) - dy)
            offs.append((ox, oy))
            kinds.append((idx_t >= mc) & (idx_t < mc + mr))
        if mp:
            idx = idx_t.t().contiguous()
            i = (idx - mc - mr).clamp(0, mp - 1)
            a, b = self._gather(self.poly_a, i), self._gather(self.poly_b, i)  # [N, K, E, 2]
            pe = p[:, None, None, :]
            ab = b - a
            t = (dot2(pe - a, ab) / dot2(ab, ab).clamp_min(_EPS)).clamp(0.0, 1.0)
            to_edge = a + t.unsqueeze(-1) * ab - pe
            arg = dot2(to_edge, to_edge).argmin(-1)
            off = torch.gather(to_edge, 2, arg[..., None, None].expand(*arg.shape, 1, 2)).squeeze(2)
            offs.append((off[..., 0].t(), off[..., 1].t()))
            kinds.append(idx_t >= mc + mr)
        if not offs:
            return p.new_zeros(idx_t.shape), p.new_zeros(idx_t.shape)
        ox, oy = offs[-1]
        for (x, y), k in zip(offs[:-1], kinds[:-1]):
            ox, oy = torch.where(k, x, ox), torch.where(k, y, oy)
        if self._has_safety and sd_t is not None:
            s = self._take(self.safety_radius.unsqueeze(-1).expand(-1, self.n_obstacles), idx_t)
            f = (sd_t / (sd_t + s).clamp_min(_EPS)).clamp_min(0.0)
            ox, oy = ox * f, oy * f
        return ox, oy

    def _polygon_signed_distance(self, p: torch.Tensor):
        a, b = self.poly_a, self.poly_b  # [B, Mp, E, 2]
        pp = p[:, None, None, :]  # [N, 1, 1, 2]
        ab = b - a
        ap = pp - a
        t = (dot2(ap, ab) / dot2(ab, ab).clamp_min(_EPS)).clamp(0.0, 1.0)
        to_edge = a + t.unsqueeze(-1) * ab - pp  # [N, Mp, E, 2]
        dist2 = dot2(to_edge, to_edge)
        d2min = dist2.amin(-1)
        # Crossing number for the inside test (horizontal ray to +x).
        py, px = pp[..., 1], pp[..., 0]
        ay, by = a[..., 1], b[..., 1]
        straddle = (ay > py) != (by > py)
        dy = torch.where(straddle, by - ay, torch.ones_like(by))
        x_cross = a[..., 0] + (py - ay) * (b[..., 0] - a[..., 0]) / dy
        inside = ((straddle & (px < x_cross)).sum(-1) % 2) == 1
        dist = d2min.sqrt()
        return torch.where(inside, -dist, dist), None

    # ------------------------------------------------------------------ swept test
    def swept_hits(
        self,
        p0: torch.Tensor,
        p1: torch.Tensor,
        sd0: torch.Tensor,
        sd1: torch.Tensor,
        seg_len: torch.Tensor,
        end_hit: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Whether the segment ``p0 -> p1`` of each boat touches any (inflated) obstacle: ``[N]`` bool.

        ``sd0``/``sd1`` are the signed distances at the two ends, ``seg_len [N]`` the segment
        lengths, ``end_hit [N]`` (optional) whether ``p1`` is inside an obstacle, if known. Since a signed distance is
        1-Lipschitz, a segment of length L with ``sd0 + sd1 > L`` cannot touch the obstacle;
        only the remaining pairs get the exact segment-versus-edges test.
        """
        hit = (sd1 <= 0).any(-1) if end_hit is None else end_hit
        # Pairs with an end point inside are hits already; including them below is harmless.
        maybe = (sd0 + sd1) <= seg_len.unsqueeze(-1)
        # The pairs in the same (row-major) order as maybe.nonzero(), found among the few rows
        # with any candidate (a nonzero over all N x M is the slowest op of the test).
        rows = maybe.any(-1).nonzero(as_tuple=True)[0]
        if rows.numel() == 0:
            return hit
        sub_n, idx_m = maybe[rows].nonzero(as_tuple=True)
        idx_n = rows[sub_n]
        idx_b = idx_n if self.n_maps > 1 else torch.zeros_like(idx_n)
        a = self.edge_a[idx_b, idx_m]  # [P, E', 2]
        b = self.edge_b[idx_b, idx_m]
        d = segment_segment_distance(p0[idx_n, None, :], p1[idx_n, None, :], a, b).amin(-1)
        touch = d <= self.edge_radius[idx_b, idx_m] + self.safety_radius[idx_b]
        swept = torch.zeros(hit.shape, device=hit.device).index_add_(0, idx_n, touch.float()) > 0
        return hit | swept
