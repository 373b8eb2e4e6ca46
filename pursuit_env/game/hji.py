"""Numerical Hamilton-Jacobi-Isaacs solver for the capture-time value (independent of the partition).

The game in the reduced space (Eqs. 2, 3): ``xdot = omega*y + vx``, ``ydot = -omega*x - nu + vy``, with the
pursuer's (nu, b*omega) in the diamond ``|nu| + b|omega| <= Vp`` and the evader's ``|(vx, vy)| <= Ve``.
The value V is the time to reach the terminal circle ``r <= l`` under optimal play (Sec. 3) and is the
viscosity solution of the stationary Isaacs equation

    max_v min_u  grad V . f(x, u, v) + 1 = 0,    V = 0 on the target.

The Hamiltonian separates (``f`` is a pursuer term plus the evader's velocity), so Isaacs' condition
holds and max-min equals min-max: this is also the upper value.

Discretisation: the monotone upwind (Markov-chain, Kushner-Dupuis) scheme. For each pair of controls the
directional derivative ``grad V . f`` is upwinded axis by axis, which gives the candidate

    V_uv = (1 + sum_k |f_k| V_k / d_k) / (sum_k |f_k| / d_k),

with V_k the upwind neighbour along axis k and d_k its distance (cut short where the segment enters the
capture circle, so that the terminal condition sits on the circle, not on the grid). Each candidate is
decreasing in the centre value, so the scheme's equation is solved exactly by ``V = max_v min_u V_uv``.

Controls. The evader's velocity is sampled on the circle ``|v| = Ve`` (the max over the disc of the
Hamiltonian is on its boundary). The pursuer's minimum is exact: within each sign pattern of (f_x, f_y)
the candidate is a ratio of affine functions of (nu, omega), so its minimum over the diamond lies on a
vertex of the diamond cut by the lines f_x = 0 and f_y = 0, i.e. at one of the 4 vertices (drive
forward/backward, rotate in place either way) or at an edge point where f_x or f_y vanishes. Those edge
points are the blended controls of the sliding mode on the universal surface (Sec. 3): with fixed edge
samples only, the scheme cannot hold the state on x = 0 and overestimates V there by O(1) * sqrt(h).

Solution: coarse-to-fine continuation; on each grid Gauss-Seidel fast sweeps (four diagonal orderings)
when no initial guess exists, then policy iteration (semismooth Newton: fix both players' controls, solve
the Markov chain's linear system with a sparse LU) until the residual ``max |T(V) - V|`` is below tol.

Outer boundary: a ghost value ``V_edge + h/(Vp - Ve)`` (the far-field radial slope of V), which keeps the
scheme monotone; values within about a capture radius of the edge of the grid are unreliable.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from pursuit_env.game import cache
from pursuit_env.params import GameParams

_SCHEME_VERSION = 2
_DOMAINS = ("quadrant", "full")
_BLOCK = 1024  # nodes per vectorised Jacobi block
# Diamond edges as (sign of nu, sign of omega): nu = s_nu*Vp*(1 - t), omega = s_om*(Vp/b)*t, t in [0, 1].
_EDGES = np.array([(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)])


@dataclass(frozen=True)
class HJIGrid:
    """A solved value grid: ``values[i, j]`` is V at ``(xs[i], ys[j])``.

    Attributes:
        params: the game parameters it was solved for.
        xs, ys: the grid nodes (quadrant domain: 0 to extent; full domain: -extent to extent).
        values: V on the nodes, shape (len(xs), len(ys)); 0 in the target.
        domain: "quadrant" (x, y >= 0, the symmetries x -> -x, y -> -y as boundary conditions) or "full".
        iterations: Newton (policy-iteration) steps on the finest grid.
        residual: max |T(V) - V| over the nodes outside the target, T the scheme's operator.
        solve_time_s: wall time of the solve (of the original solve when loaded from the cache).
        settings: every setting of the solve (the cache key is a hash of it).
    """

    params: GameParams
    xs: np.ndarray
    ys: np.ndarray
    values: np.ndarray
    domain: str
    iterations: int
    residual: float
    solve_time_s: float
    settings: dict = field(default_factory=dict)

    def interpolate(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Bilinear interpolation of V at reduced states (x, y) (broadcast, vectorized)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("HJIGrid.interpolate: x and y must be finite")
        if self.domain == "quadrant":
            x, y = np.abs(x), np.abs(y)  # V is even in x and in y (mirror symmetries of Eq. 2)
        for name, q, nodes in (("x", x, self.xs), ("y", y, self.ys)):
            slack = 1e-9 * max(1.0, abs(nodes[-1]))
            if np.any((q < nodes[0] - slack) | (q > nodes[-1] + slack)):
                where = " (|value| for the quadrant domain)" if self.domain == "quadrant" else ""
                raise ValueError(f"HJIGrid.interpolate: {name} outside the grid [{nodes[0]}, {nodes[-1]}]{where}")
        fx = np.clip((x - self.xs[0]) / (self.xs[1] - self.xs[0]), 0.0, len(self.xs) - 1.0)
        fy = np.clip((y - self.ys[0]) / (self.ys[1] - self.ys[0]), 0.0, len(self.ys) - 1.0)
        i = np.minimum(np.floor(fx).astype(int), len(self.xs) - 2)
        j = np.minimum(np.floor(fy).astype(int), len(self.ys) - 2)
        tx, ty = fx - i, fy - j
        v = self.values
        return (
            (1 - tx) * (1 - ty) * v[i, j]
            + tx * (1 - ty) * v[i + 1, j]
            + (1 - tx) * ty * v[i, j + 1]
            + tx * ty * v[i + 1, j + 1]
        )


def pursuer_vertices_and_edges(params: GameParams, n_edge: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(nu, omega): the diamond's 4 vertices (Eq. 3) and n_edge evenly spaced points inside each edge."""
    if isinstance(n_edge, bool) or not isinstance(n_edge, int) or n_edge < 0:
        raise ValueError(f"n_edge must be a non-negative integer, got {n_edge!r}")
    vp, b = params.v_pursuer, params.b
    nu = [vp, -vp, 0.0, 0.0]
    omega = [0.0, 0.0, vp / b, -vp / b]
    t = np.arange(1, n_edge + 1) / (n_edge + 1)
    for s_nu, s_om in _EDGES:
        nu.extend(s_nu * vp * (1 - t))
        omega.extend(s_om * vp / b * t)
    return np.array(nu), np.array(omega)


def evader_controls(params: GameParams, n_evader: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """(vx, vy) sampled evenly on the circle of radius Ve (the max over the disc is on its boundary)."""
    if isinstance(n_evader, bool) or not isinstance(n_evader, int) or n_evader < 4:
        raise ValueError(f"n_evader must be an integer >= 4, got {n_evader!r}")
    a = 2 * np.pi * np.arange(n_evader) / n_evader
    return params.v_evader * np.cos(a), params.v_evader * np.sin(a)


def cache_dir() -> Path:
    """The solution cache: $PURSUIT_ENV_CACHE if set, else ~/.cache/pursuit_env/ (`pursuit_env.game.cache`)."""
    return cache.cache_dir()


def _target_distances(xs: np.ndarray, ys: np.ndarray, l: float, h: float) -> np.ndarray:
    """Distances to the 4 neighbours (-x, +x, -y, +y), shape (4, nx, ny), cut where a segment enters r <= l."""
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    outside = np.hypot(X, Y) > l * (1 + 1e-9)
    dists = []
    for axis, sign in ((0, -1), (0, 1), (1, -1), (1, 1)):
        a, c = (X, Y) if axis == 0 else (Y, X)
        entering = outside & (np.hypot(a + sign * h, c) <= l * (1 + 1e-9))
        # Coming from outside, the circle is crossed where |a'| = sqrt(l^2 - c^2).
        t = np.abs(a) - np.sqrt(np.maximum(l * l - c * c, 0.0))
        dists.append(np.where(entering, np.clip(t, 1e-3 * h, h), h))
    return np.stack(dists)


class _Solver:
    """The upwind scheme on one grid, padded with one ghost layer; candidate evaluation in float32.

    Diagonal sweeps: for the ordering (x up, y up) every node of the diagonal i + j = k depends only on
    the diagonals k - 1 (already updated) and k + 1, so a diagonal is one vectorised step of an exact
    Gauss-Seidel sweep; the other orderings use i - j and the reversed order.
    """

    def __init__(
        self,
        params: GameParams,
        xs: np.ndarray,
        ys: np.ndarray,
        domain: str,
        n_edge: int,
        n_evader: int,
        init: np.ndarray | None = None,
    ) -> None:
        self.params, self.xs, self.ys, self.domain = params, xs, ys, domain
        self.h = float(xs[1] - xs[0])
        f32 = np.float32
        nu, omega = pursuer_vertices_and_edges(params, n_edge)
        self.nu0, self.omega0 = nu.astype(f32), omega.astype(f32)
        self.s_nu, self.s_om = _EDGES[:, 0].astype(f32), _EDGES[:, 1].astype(f32)
        vx, vy = evader_controls(params, n_evader)
        self.vx, self.vy = vx.astype(f32)[None, None, :], vy.astype(f32)[None, None, :]
        nx, ny = len(xs), len(ys)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        self.target = np.hypot(X, Y) <= params.l * (1 + 1e-9)  # tolerance: mirror-exact at r = l
        dists = _target_distances(xs, ys, params.l, self.h)
        # Outer ghosts hold V_self + c: the term moves to the left-hand side (weight 0, a constant instead),
        # which solves that self-reference exactly instead of by a slowly converging fixed point.
        edge = np.zeros((4, nx, ny), dtype=bool)
        edge[1, -1, :] = edge[3, :, -1] = True
        if domain == "full":
            edge[0, 0, :] = edge[2, :, 0] = True
        self.ghost_slope = self.h / (params.v_pursuer - params.v_evader)
        self.W = np.where(edge, 0.0, 1.0 / dists)  # weight of the neighbour value, per direction
        self.C = np.where(edge, self.ghost_slope / self.h, 0.0)  # constant term, per direction
        near = ~self.target & np.any((dists < self.h) | edge, axis=0)
        if init is None:
            # Rotate to face the evader (either end of the robot), then chase: a rough over-estimate.
            R, phi = np.hypot(X, Y), np.arctan2(np.abs(X), np.abs(Y))
            v_rel = params.v_pursuer - params.v_evader
            init = 2.0 * (R - params.l) / v_rel + 2.0 * phi * params.b / params.v_pursuer
        self.P = np.zeros((nx + 2, ny + 2), dtype=f32)
        self.P[1:-1, 1:-1] = np.where(self.target, 0.0, init)
        self._refresh_ghosts()
        self.diagonals: dict[str, list[tuple]] = {}
        I, J = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        for family, key in (("sum", I + J), ("diff", I - J)):
            diags = []
            for k in range(int(key.min()), int(key.max()) + 1):
                sel = (key == k) & ~self.target
                if not np.any(sel):
                    continue
                ii, jj = I[sel], J[sel]
                sub = np.flatnonzero(near[ii, jj])
                special = tuple(a[:, ii[sub], jj[sub]].astype(f32)[:, None, :, None] for a in (self.W, self.C))
                diags.append((ii, jj, xs[ii].astype(f32), ys[jj].astype(f32), sub, special))
            self.diagonals[family] = diags
        # Blocks of nodes for the Jacobi passes (evaluate, residual): large arrays, few numpy calls.
        free_i, free_j = np.nonzero(~self.target)
        self.blocks = []
        for start in range(0, len(free_i), _BLOCK):
            ii, jj = free_i[start : start + _BLOCK], free_j[start : start + _BLOCK]
            sub = np.flatnonzero(near[ii, jj])
            special = tuple(a[:, ii[sub], jj[sub]].astype(f32)[:, None, :, None] for a in (self.W, self.C))
            self.blocks.append((ii, jj, xs[ii].astype(f32), ys[jj].astype(f32), sub, special))

    @property
    def V(self) -> np.ndarray:
        return self.P[1:-1, 1:-1]

    def _refresh_ghosts(self) -> None:
        P, c = self.P, self.ghost_slope
        P[-1, 1:-1] = P[-2, 1:-1] + c
        P[1:-1, -1] = P[1:-1, -2] + c
        if self.domain == "quadrant":
            P[0, 1:-1] = P[2, 1:-1]
            P[1:-1, 0] = P[1:-1, 2]
        else:
            P[0, 1:-1] = P[1, 1:-1] + c
            P[1:-1, 0] = P[1:-1, 1] + c

    def _pursuer_candidates(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(nu, omega), shape (K, n, A): the fixed vertices/edge points and the edge points of f_x, f_y = 0."""
        vp, b = np.float32(self.params.v_pursuer), np.float32(self.params.b)
        s_nu, s_om = self.s_nu[:, None, None], self.s_om[:, None, None]
        k0, n, n_a = len(self.nu0), len(x), self.vx.shape[2]
        t = np.empty((8, n, n_a), dtype=np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            # f_x = omega*y + vx = 0 on edge e: t = -vx*b / (s_om*Vp*y).
            np.divide(-self.vx * b, (s_om * vp) * y[None, :, None], out=t[:4])
            # f_y = -omega*x - nu + vy = 0 on edge e: t = (s_nu*Vp - vy) / (s_nu*Vp - s_om*Vp*x/b).
            np.divide(s_nu * vp - self.vy, s_nu * vp - (s_om * vp / b) * x[None, :, None], out=t[4:])
        np.fmax(t, 0.0, out=t)  # fmax/fmin also send 0/0 to 0; off an edge, its vertex is a candidate anyway
        np.fmin(t, 1.0, out=t)
        nu = np.empty((k0 + 8, n, n_a), dtype=np.float32)
        omega = np.empty_like(nu)
        nu[:k0] = self.nu0[:, None, None]
        omega[:k0] = self.omega0[:, None, None]
        s_nu8, s_om8 = np.concatenate([s_nu, s_nu]), np.concatenate([s_om, s_om])
        np.multiply(1.0 - t, s_nu8 * vp, out=nu[k0:])
        np.multiply(t, s_om8 * (vp / b), out=omega[k0:])
        return nu, omega

    def _update(self, block: tuple, policy: bool = False) -> np.ndarray | tuple[np.ndarray, ...]:
        """max_v min_u V_uv at the nodes of a block, from the current neighbour values.

        Arrays are laid out (pursuer candidate, node, evader direction). With policy=True also returns
        the optimal (nu, omega, evader direction index) per node.
        """
        ii, jj, x, y, sub, special = block
        P = self.P
        pi, pj = ii + 1, jj + 1
        v_mx, v_px = P[pi - 1, pj][None, :, None], P[pi + 1, pj][None, :, None]
        v_my, v_py = P[pi, pj - 1][None, :, None], P[pi, pj + 1][None, :, None]
        nu, omega = self._pursuer_candidates(x, y)
        fx = omega * y[None, :, None]
        fx += self.vx
        fy = omega * x[None, :, None]
        np.subtract(self.vy, fy, out=fy)
        fy -= nu
        # |f| * (upwind neighbour value) = max(f*V_plus, -f*V_minus), as V >= 0.
        num = np.maximum(fx * v_px, fx * -v_mx)
        num += np.maximum(fy * v_py, fy * -v_my)
        num += np.float32(self.h)
        den = np.abs(fx)
        den += np.abs(fy)
        np.maximum(den, np.float32(1e-30), out=den)  # f = 0: the state never moves, V_uv ~ inf
        cand = np.divide(num, den, out=num)
        if len(sub):
            # Near the capture circle (cut distances) and the outer ghosts: the general form.
            (w_mx, w_px, w_my, w_py), (c_mx, c_px, c_my, c_py) = special
            fxs, fys = fx[:, sub], fy[:, sub]
            axs, ays, pxs, pys = np.abs(fxs), np.abs(fys), fxs > 0, fys > 0
            g_x = axs * np.where(pxs, w_px, w_mx)
            g_y = ays * np.where(pys, w_py, w_my)
            n_sub = (
                1.0
                + g_x * np.where(pxs, v_px[:, sub], v_mx[:, sub])
                + g_y * np.where(pys, v_py[:, sub], v_my[:, sub])
                + axs * np.where(pxs, c_px, c_mx)
                + ays * np.where(pys, c_py, c_my)
            )
            with np.errstate(divide="ignore"):
                cand[:, sub] = n_sub / (g_x + g_y)
        if not policy:
            return cand.min(axis=0).max(axis=1)
        u_star = cand.argmin(axis=0)  # (n, A)
        best = np.take_along_axis(cand, u_star[None], axis=0)[0]
        a_star = best.argmax(axis=1)
        rows = np.arange(len(a_star))
        u_star = u_star[rows, a_star]
        return best[rows, a_star], nu[u_star, rows, a_star], omega[u_star, rows, a_star], a_star

    def sweep(self, family: str, reverse: bool) -> None:
        diags = self.diagonals[family]
        for diag in reversed(diags) if reverse else diags:
            self.P[diag[0] + 1, diag[1] + 1] = self._update(diag)
            self._refresh_ghosts()

    def cycle(self) -> float:
        """The four Gauss-Seidel orderings once; returns the largest change."""
        before = self.V.copy()
        self.sweep("sum", False)
        self.sweep("diff", False)
        self.sweep("sum", True)
        self.sweep("diff", True)
        return float(np.max(np.abs(self.V - before)))

    def evaluate(self) -> tuple[float, tuple[np.ndarray, ...]]:
        """One Jacobi application of the scheme: the residual max |T(V) - V| and the optimal controls."""
        parts, res = [], 0.0
        for diag in self.blocks:
            new, nu, omega, a = self._update(diag, policy=True)
            res = max(res, float(np.max(np.abs(new - self.P[diag[0] + 1, diag[1] + 1]))))
            parts.append((diag[0], diag[1], nu, omega, a))
        return res, tuple(np.concatenate(z) for z in zip(*parts, strict=True))

    def newton(self, policy: tuple[np.ndarray, ...]) -> bool:
        """One policy-iteration (semismooth Newton) step: V := the value of the fixed controls `policy`.

        The fixed controls make the scheme the linear system of a Markov chain (an M-matrix when the chain
        reaches the target), solved with a sparse LU. Returns False, V unchanged, when it is singular.
        """
        nx, ny = len(self.xs), len(self.ys)
        ii, jj, nu, omega, a = policy
        nu, omega = nu.astype(float), omega.astype(float)
        vx, vy = evader_controls(self.params, self.vx.shape[2])
        fx = omega * self.ys[jj] + vx[a]
        fy = vy[a] - omega * self.xs[ii] - nu
        m = len(ii)
        index = np.full((nx, ny), -1)
        index[ii, jj] = np.arange(m)
        rows, cols, vals = [np.arange(m)], [np.arange(m)], [np.zeros(m)]
        rhs = np.ones(m)
        for k, (f, di, dj) in enumerate(((fx, -1, 0), (fx, 1, 0), (fy, 0, -1), (fy, 0, 1))):
            g = np.abs(f) * ((f < 0) if di + dj < 0 else (f > 0))
            w = g * self.W[k, ii, jj]
            vals[0] += w
            rhs += g * self.C[k, ii, jj]
            ni, nj = ii + di, jj + dj
            if self.domain == "quadrant":
                ni, nj = np.abs(ni), np.abs(nj)  # the mirror ghosts
            inside = (ni < nx) & (nj < ny) & (ni >= 0) & (nj >= 0)
            nbr = np.full(m, -1)
            nbr[inside] = index[ni[inside], nj[inside]]
            use = (nbr >= 0) & (w > 0)  # target neighbours hold 0; outer ghosts are on the left already
            rows.append(np.flatnonzero(use))
            cols.append(nbr[use])
            vals.append(-w[use])
        if np.any(vals[0] <= 0):
            return False
        A = scipy.sparse.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), (m, m))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                sol = scipy.sparse.linalg.spsolve(A, rhs)
            except RuntimeError:
                return False
        if not (np.all(np.isfinite(sol)) and np.all(sol >= 0)):
            return False
        self.P[ii + 1, jj + 1] = sol
        self._refresh_ghosts()
        return True

    def solve(self, tol: float, max_iterations: int, verbose: bool = False) -> tuple[int, float]:
        """Safeguarded policy iteration: a Newton step is kept only if it lowers the residual, else a
        Gauss-Seidel cycle is run instead. Returns (Newton steps tried, final residual)."""
        res, policy = self.evaluate()
        steps = 0
        while res >= tol and steps < max_iterations:
            steps += 1
            saved = self.P.copy()
            accepted = False
            if self.newton(policy):
                new_res, new_policy = self.evaluate()
                accepted = new_res < res
            if accepted:
                res, policy = new_res, new_policy
            else:
                self.P = saved
                self.cycle()
                res, policy = self.evaluate()
            if verbose:
                kind = "Newton" if accepted else "sweep"
                print(f"h={self.h:.4g} step {steps} ({kind}): residual {res:.3e}")
        return steps, res


def solve_hji(
    params: GameParams,
    *,
    extent: float = 6.0,
    resolution: float = 0.02,
    domain: str = "quadrant",
    n_evader: int = 64,
    n_edge: int = 0,
    tol: float = 2e-5,
    max_iterations: int = 40,
    coarsest: float = 0.1,
    use_cache: bool = True,
    verbose: bool = False,
) -> HJIGrid:
    """The capture-time value of the game of Eqs. 2-3: max_v min_u grad V . f + 1 = 0, V = 0 on r <= l.

    Args:
        params: the game (Vp, Ve, b, l).
        extent: half-width of the square [-extent, extent]^2 (quadrant domain: [0, extent]^2).
        resolution: grid spacing h; extent/h must be an integer. 0.02 is the fine default (about 25 s on
            one core), 0.1 a coarse one for fast tests (about 2 s).
        domain: "quadrant" (first quadrant, the x -> -x and y -> -y symmetries as mirror boundary
            conditions; 4x cheaper) or "full" (the whole square, no symmetry imposed).
        n_evader: evader directions on the circle |v| = Ve.
        n_edge: extra fixed pursuer controls per diamond edge (the exact minimum needs none).
        tol: stop when the residual max |T(V) - V| of the scheme is below tol (float32 floor ~ 4e-6).
        max_iterations: cap on Newton (policy-iteration) steps per grid level.
        coarsest: the coarsest grid spacing of the coarse-to-fine continuation.
        use_cache: load/store the result as .npz in cache_dir(), keyed by a hash of all settings (the scheme's
            version among them); a file is validated on load (key, shapes, SHA-256, values finite and >= 0) and
            rebuilt with a `CacheWarning` when it fails, and written atomically (`pursuit_env.game.cache`).
        verbose: print the residual per Newton step.
    """
    if not isinstance(params, GameParams):
        raise ValueError(f"params must be a GameParams, got {type(params).__name__}")
    if domain not in _DOMAINS:
        raise ValueError(f"domain must be one of {_DOMAINS}, got {domain!r}")
    if not (math.isfinite(extent) and extent > params.l):
        raise ValueError(f"extent must be finite and larger than l={params.l}, got {extent!r}")
    if not (math.isfinite(resolution) and 0 < resolution <= params.l / 2):
        raise ValueError(f"resolution must be in (0, l/2] = (0, {params.l / 2}], got {resolution!r}")
    n_cells = extent / resolution
    if abs(n_cells - round(n_cells)) > 1e-6 * n_cells:
        raise ValueError(f"extent/resolution must be an integer, got {extent}/{resolution} = {n_cells}")
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be positive, got {tol!r}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
        raise ValueError(f"max_iterations must be a positive integer, got {max_iterations!r}")
    if not (math.isfinite(coarsest) and coarsest > 0):
        raise ValueError(f"coarsest must be positive, got {coarsest!r}")
    pursuer_vertices_and_edges(params, n_edge)  # validates n_edge
    evader_controls(params, n_evader)  # validates n_evader

    n = int(round(n_cells))
    settings = {
        "version": _SCHEME_VERSION,
        "v_pursuer": float(params.v_pursuer),
        "v_evader": float(params.v_evader),
        "b": float(params.b),
        "l": float(params.l),
        "extent": float(extent),
        "resolution": float(resolution),
        "domain": domain,
        "n_evader": n_evader,
        "n_edge": n_edge,
        "tol": float(tol),
        "max_iterations": max_iterations,
        "coarsest": float(coarsest),
    }
    path = cache.cache_path("hji", settings)
    n_nodes = n + 1 if domain == "quadrant" else 2 * n + 1
    shapes = {"xs": (n_nodes,), "ys": (n_nodes,), "values": (n_nodes, n_nodes), "iterations": (),
              "residual": (), "solve_time_s": ()}
    data = cache.load(path, settings, shapes) if use_cache else None
    if data is not None and not (np.all(np.isfinite(data["values"])) and np.all(data["values"] >= 0)):
        warnings.warn(f"ignoring cache file {path}: negative or non-finite values; rebuilding", cache.CacheWarning,
                      stacklevel=2)
        data = None
    if data is not None:
        return HJIGrid(
            params=params,
            xs=data["xs"],
            ys=data["ys"],
            values=data["values"],
            domain=domain,
            iterations=int(data["iterations"]),
            residual=float(data["residual"]),
            solve_time_s=float(data["solve_time_s"]),
            settings=settings,
        )

    t0 = time.perf_counter()
    levels = [n]  # coarse-to-fine: grids 2^k times coarser, each the initial guess of the next
    while levels[-1] % 2 == 0 and extent / (levels[-1] // 2) <= coarsest:
        levels.append(levels[-1] // 2)
    previous: HJIGrid | None = None
    for m in reversed(levels):
        xs = np.linspace(0.0, extent, m + 1) if domain == "quadrant" else np.linspace(-extent, extent, 2 * m + 1)
        ys = xs.copy()
        init = None
        if previous is not None:
            init = previous.interpolate(*np.meshgrid(xs, ys, indexing="ij"))
        solver = _Solver(params, xs, ys, domain, n_edge, n_evader, init)
        iterations, residual = solver.solve(tol, max_iterations, verbose)
        previous = HJIGrid(params, xs, ys, solver.V.astype(float), domain, iterations, math.nan, math.nan)
    solve_time = time.perf_counter() - t0
    grid = HJIGrid(
        params=params,
        xs=xs,
        ys=ys,
        values=solver.V.astype(float),
        domain=domain,
        iterations=iterations,
        residual=residual,
        solve_time_s=solve_time,
        settings=settings,
    )
    if use_cache:
        arrays = {"xs": xs, "ys": ys, "values": grid.values, "iterations": np.float64(iterations),
                  "residual": np.float64(residual), "solve_time_s": np.float64(solve_time)}
        cache.save(path, arrays, settings, strict=False)
    return grid
