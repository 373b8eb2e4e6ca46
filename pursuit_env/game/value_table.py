"""A cached table of the R_R value for the fast path of ``game_value`` (boundary-fitted, exact surfaces).

In quadrant 1, R_R is the set of states beyond a radius r_b(phi) along each ray from the pursuer (Theorem 1,
checked in tests/game/test_value_table.py): the TS for phi < phi_TS (Lemma 1), the barrier up to phi = S
(Lemma 3, Eq. 15) and the terminal circle r = l beyond (the non-usable part). The table uses the coordinates

    u = sqrt(1 - r_b(phi)/r) in [0, 1),   phi in [0, pi/2],

and stores W = V - r/(Vp - Ve), the value less its far-field growth (V grows at 1/(Vp - Ve) per metre far from
the pursuer), on a grid whose phi nodes include phi_TS and S. So

* every node lies in R_R (u = 0 is the R_S boundary approached from R_R, u -> 1 is r -> infinity), and no
  cell straddles the barrier, where the value jumps, or the TS;
* nodes in u are graded towards the boundary (r - r_b ~ u^2): next to the TS and the barrier the
  curvature of V grows like 1/(r - r_b) (measured in docs/value.md), and this grading keeps the interpolation
  error of every cell about the same; the first cells are finer still (``u_nodes``), and the bearings are
  graded towards phi_TS (``phi_nodes``), for the Lemma 1 point;
* the kinks of V on the universal surface (phi = 0) and the dispersal surface (phi = pi/2) are grid lines
  of the folded quadrant, and the corners of r_b at phi_TS and S are nodes;
* the whole plane is covered with one smooth variable: W -> W_inf(phi) + O(1/r) far away.

Bilinear interpolation of W in (u, phi) then has a small, measured error (docs/value.md); states in R_S, on
the axes and inside the capture circle never use the table (their value is in closed form).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pursuit_env.game import partition
from pursuit_env.params import GameParams

FINE_INTERVALS = 4096
"""Uniform intervals per segment of the fine r_b grid that ``ValueTable.lookup`` interpolates (``fine_phi``)."""

R_FAR = (1e4, 5e3)
"""The u = 1 row (r = infinity) is the linear extrapolation in r_b/r from r = these multiples of r_b, error O(1/r^2)."""


def boundary_radius(phi: np.ndarray, params: GameParams) -> np.ndarray:
    """r_b(phi) in quadrant 1: R_R = {r > r_b(phi)} (TS below phi_TS, barrier up to S, then r = l).

    The TS point at bearing phi is the switching point P(s, tau_s(s)) of the straight path from the usable-part
    angle s (Lemma 6, Eq. 11 with s for S); its bearing grows with s from 0 at s* = atan(rho_v rho_d) (the focal
    point) to phi_TS at s = S, so s is found by bisection (60 halvings: to rounding).
    """
    phi = np.asarray(phi, dtype=float)
    S, phi_ts = params.S, params.phi_ts
    out = np.full(phi.shape, float(params.l))
    bar = (phi >= phi_ts) & (phi < S)
    out[bar] = partition.barrier_radius(phi[bar], params)
    ts = phi < phi_ts
    if np.any(ts):
        target = phi[ts]
        lo = np.full(target.shape, params.tributary_angle)
        hi = np.full(target.shape, S)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            p = partition.straight_path_point(mid, partition.switching_retro_time(mid, params), params)
            below = np.arctan2(p[..., 0], p[..., 1]) < target
            lo = np.where(below, mid, lo)
            hi = np.where(below, hi, mid)
        p = partition.straight_path_point(hi, partition.switching_retro_time(hi, params), params)
        out[ts] = np.hypot(p[..., 0], p[..., 1])
    return out


def _graded(a: float, b: float, h: float, grade: float, h_min: float, toward: float) -> np.ndarray:
    """Nodes on [a, b): steps of clip((grade - 1) * distance to ``toward``, h_min, h), marched from the end at
    ``toward`` (a or b) and scaled to fit [a, b] exactly."""
    d = [0.0]
    while d[-1] < b - a:
        d.append(d[-1] + min(h, max(h_min, (grade - 1.0) * d[-1])))
    d = np.array(d) * ((b - a) / d[-1])
    x = a + d if toward == a else b - d[::-1]
    return x[:-1]


def u_nodes(n: int, grade: float = 1.15) -> np.ndarray:
    """Nodes on [0, 1]: spacing 1/n, graded geometrically (ratio ``grade``, from 1/(32 n)) towards u = 0.

    Next to the boundary V is close to linear in r - r_b ~ u^2 with a large slope near the Lemma 1 point
    (about 100 s/m with the defaults), so its curvature in u needs cells finer than 1/n there.
    """
    return np.append(_graded(0.0, 1.0, 1.0 / n, grade, 1.0 / (32 * n), 0.0), 1.0)


def phi_nodes(params: GameParams, n: int, grade: float = 1.15) -> np.ndarray:
    """About n bearings on [0, pi/2], plus grading: spacing pi/(2n) on each of [0, phi_TS], [phi_TS, S] and
    [S, pi/2] (>= 3 intervals each), shrinking geometrically (ratio ``grade``, down to 0.0256/n rad, 2e-4 rad
    for n = 128) towards phi_TS, where the R_R value is singular at the Lemma 1 point (the TS meets the barrier).
    """
    cuts = [0.0, params.phi_ts, params.S, math.pi / 2]
    nodes = [np.array([math.pi / 2])]
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        k = max(3, int(round(n * (b - a) / (math.pi / 2))))
        h = (b - a) / k
        if params.phi_ts in (a, b):
            nodes.append(_graded(a, b, h, grade, 0.0256 / n, params.phi_ts))
        else:
            nodes.append(np.linspace(a, b, k + 1)[:-1])
    phi = np.concatenate(nodes)
    phi.sort()
    return phi


def fine_phi(params: GameParams, m: int = FINE_INTERVALS) -> np.ndarray:
    """Bearings of the fine r_b grid: m uniform intervals on each of [0, phi_TS], [phi_TS, S], [S, pi/2]."""
    cuts = [0.0, params.phi_ts, params.S, math.pi / 2]
    return np.concatenate([np.linspace(a, b, m + 1) for a, b in zip(cuts[:-1], cuts[1:], strict=True)])


@dataclass(frozen=True)
class _Locator:
    """O(1) cell location on a non-uniform 1-D grid: uniform bins (at most ``MAX_BINS``), each holding the index
    of the last node at or below its left edge; ``steps`` comparisons (1 when no bin is wider than the smallest
    cell) finish the search."""

    nodes: np.ndarray
    scale: float
    first: np.ndarray
    steps: int

    MAX_BINS = 1 << 20

    @classmethod
    def build(cls, nodes: np.ndarray) -> _Locator:
        span = float(nodes[-1] - nodes[0])
        n_bins = min(int(math.ceil(1.01 * span / float(np.min(np.diff(nodes))))) + 1, cls.MAX_BINS)
        scale = n_bins / span
        edges = nodes[0] + np.arange(n_bins + 1) / scale
        first = np.clip(np.searchsorted(nodes, edges, side="right") - 1, 0, len(nodes) - 2)
        steps = max(1, int(np.max(np.diff(first))) + 1)  # nodes inside one bin, plus one for rounding
        return cls(nodes, scale, first[:-1], steps)

    def locate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(cell index, fraction in the cell) of each x; outside the grid the end cells extrapolate."""
        nodes = self.nodes
        b = np.clip(((x - nodes[0]) * self.scale).astype(np.intp), 0, len(self.first) - 1)
        j = self.first[b]
        for _ in range(self.steps):
            j = np.minimum(j + (x >= nodes[j + 1]), len(nodes) - 2)
        x0 = nodes[j]
        return j, (x - x0) / (nodes[j + 1] - x0)


@dataclass(frozen=True)
class ValueTable:
    """W = V - r/(Vp - Ve) of R_R on the (u, phi) grid described in the module docstring.

    Attributes:
        params: the game.
        u: nodes on [0, 1] (u = sqrt(1 - r_b(phi)/r), ``u_nodes``).
        phi: bearing nodes on [0, pi/2] (``phi_nodes``).
        r_bound: r_b at the phi nodes (``boundary_radius``).
        r_fine: r_b at ``fine_phi(params)`` (3 uniform segments, kinks at their ends), linearly interpolated
            by ``lookup`` to place a state relative to the boundary (error ~1e-9 r_b).
        w: W at the nodes, shape (len(u), len(phi)).
    """

    params: GameParams
    u: np.ndarray
    phi: np.ndarray
    r_bound: np.ndarray
    r_fine: np.ndarray
    w: np.ndarray
    _u_at: _Locator = field(init=False, repr=False, compare=False)
    _phi_at: _Locator = field(init=False, repr=False, compare=False)
    _segments: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.w.shape != (len(self.u), len(self.phi)):
            raise ValueError(f"ValueTable: w has shape {self.w.shape}, expected {(len(self.u), len(self.phi))}")
        m = len(self.r_fine) // 3 - 1
        if len(self.r_fine) != 3 * (m + 1) or m < 1:
            raise ValueError(f"ValueTable: r_fine must hold 3 segments of m + 1 points, got {len(self.r_fine)}")
        object.__setattr__(self, "_u_at", _Locator.build(self.u))
        object.__setattr__(self, "_phi_at", _Locator.build(self.phi))
        cuts = np.array([0.0, self.params.phi_ts, self.params.S, math.pi / 2])
        object.__setattr__(self, "_segments", (cuts[:-1], m / np.diff(cuts), np.arange(3) * (m + 1), m))

    def states(self) -> np.ndarray:
        """The quadrant-1 states of the nodes with u < 1, shape (len(u) - 1, len(phi), 2)."""
        return node_states(self.u[:-1], self.phi, self.r_bound)

    def boundary(self, phi: np.ndarray) -> np.ndarray:
        """r_b at bearings phi in [0, pi/2], interpolated from ``r_fine``."""
        start, scale, offset, m = self._segments
        seg = (phi >= self.params.phi_ts).astype(np.intp) + (phi >= self.params.S)
        t = (phi - start[seg]) * scale[seg]
        k = np.clip(t.astype(np.intp), 0, m - 1)
        idx = k + offset[seg]
        r0 = self.r_fine[idx]
        return r0 + (t - k) * (self.r_fine[idx + 1] - r0)

    def lookup(self, folded: np.ndarray) -> np.ndarray:
        """Interpolated V at quadrant-1 states (N, 2) of R_R (other states: meaningless numbers)."""
        q = np.asarray(folded, dtype=float)
        x, y = q[:, 0], q[:, 1]
        r = np.hypot(x, y)
        phi = np.arctan2(x, y)
        j, fp = self._phi_at.locate(phi)
        # States just inside the linearised boundary (r < r_b) take the boundary's value.
        i, fz = self._u_at.locate(np.sqrt(np.maximum(1.0 - self.boundary(phi) / r, 0.0)))
        n_col = self.w.shape[1]
        flat = self.w.reshape(-1)
        k = i * n_col + j
        w00, w01 = flat.take(k), flat.take(k + 1)
        w10, w11 = flat.take(k + n_col), flat.take(k + n_col + 1)
        w0 = w00 + fp * (w01 - w00)
        w1 = w10 + fp * (w11 - w10)
        return w0 + fz * (w1 - w0) + r * (1.0 / (self.params.v_pursuer - self.params.v_evader))


def node_states(u: np.ndarray, phi: np.ndarray, r_bound: np.ndarray) -> np.ndarray:
    """States r_b(phi)/(1 - u^2) (sin phi, cos phi) for every (u, phi) pair (u < 1), shape (len(u), len(phi), 2)."""
    u = np.asarray(u, dtype=float)
    r = r_bound[None, :] / (1.0 - u * u)[:, None]
    return np.stack([r * np.sin(phi)[None, :], r * np.cos(phi)[None, :]], axis=-1)
