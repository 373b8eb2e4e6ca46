"""The value of the game: the optimal capture time from a reduced-space state (Isaacs; Ruiz et al. 2013).

Method of characteristics, in retro-time from the usable part:

* **Region I** (straight phase only): the straight family of Eq. 11 (s for S) is inverted in closed form
  (``partition.straight_characteristic``): V = tau.
* **Universal surface** (x = 0, y >= y_c): a sliding surface. Keeping the evader dead ahead costs the DDR
  the turn rate the evader's sideways speed forces; the evader's best is to run at atan(b/y) off the line of
  sight, so dV/dy = 1/(Vp - Ve sqrt(1 + b^2/y^2)) with V(0, y_c) = l/Ve (the focal point of Region I).
  The integral is evaluated by Gauss-Legendre quadrature.
* **R_R** (rotation phase, Regions II and III and the DS, Table 1): the DDR rotates in place at Vp/b until
  the state enters R_S. With the pursuer's control fixed, the evader's costate is constant in the world frame
  (Lemma 7), so its optimal path is a straight line at full speed and
  V(p) = max over world headings d of [sigma_exit(d) + V(exit point)],
  the exit being the first crossing into Region I (the TS or the barrier) or onto the US. This is the
  rotation phase of the characteristics traced back from every exit point at once: the maximizing heading is
  the characteristic through p, and it needs no closed form for the tributaries of the US or the paths that
  reach the barrier from below.
* **Mirror images**: x -> -x and y -> -y (driving backward). On the dispersal surface y = 0 both rotation
  directions give the same time (the pursuer takes the smaller; they are equal by symmetry).

The max over d is a 1-D search (coarse grid + golden-section refinement) and the exit a marched root
(bisection to ~1e-9 s), so ``game_value`` is exact to about 1e-6 s and costs a few milliseconds per state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pursuit_env.game import partition
from pursuit_env.params import GameParams

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(48)


def universal_surface_value(y: np.ndarray, params: GameParams) -> np.ndarray:
    """Value on the US at (0, y), y >= y_c: l/Ve + int_{y_c}^{y} dr / (Vp - Ve sqrt(1 + b^2/r^2)).

    Below y_c on the axis the value is the Region I one, (y - l)/(Vp - Ve); the two meet at y_c.
    """
    y = np.asarray(y, dtype=float)
    yc = params.y_c
    hi = np.maximum(y, yc)
    # Substitute r = yc / w, w in (yc/hi, 1], which maps an unbounded range onto a bounded one smoothly.
    w_lo = yc / hi
    half = 0.5 * (1.0 - w_lo)
    w = w_lo[..., None] + half[..., None] * (_GL_NODES + 1.0)
    r = yc / w
    integrand = 1.0 / (params.v_pursuer - params.v_evader * np.sqrt(1.0 + (params.b / r) ** 2)) * (yc / w**2)
    integral = half * np.sum(integrand * _GL_WEIGHTS, axis=-1)
    below = (y - params.l) / (params.v_pursuer - params.v_evader)
    return np.where(y >= yc, params.l / params.v_evader + integral, below)


def straight_region_value(reduced_state: np.ndarray, params: GameParams) -> np.ndarray:
    """Value in R_S (Region I and the US), quadrant-1 folded; NaN for states outside R_S."""
    q = np.abs(np.asarray(reduced_state, dtype=float))
    _, tau = partition.straight_characteristic(q, params)
    region_one = partition.in_region_one(q, params)
    on_us = (q[..., 0] == 0) & (q[..., 1] >= params.y_c)
    value = np.where(region_one, tau, np.nan)
    return np.where(on_us, universal_surface_value(q[..., 1], params), value)


@dataclass(frozen=True)
class RotationPhaseSolution:
    """Result of the R_R search: value, the evader's optimal world heading (folded frame) and exit data."""

    value: np.ndarray
    evader_heading: np.ndarray  # world angle, CCW from +x, in the frame where the state was given
    exit_time: np.ndarray
    exit_state: np.ndarray


def _exit_mask(x: np.ndarray, y: np.ndarray, params: GameParams) -> np.ndarray:
    """True where a quadrant-1 state has left R_R: Region I, across the y-axis (US), or captured.

    A fused copy of ``partition.in_region_one`` (same formulas) for the hot loop of the R_R search.
    """
    yc, l = params.y_c, params.l
    dy = y - yc
    dd = x * x + dy * dy
    fd = yc * dy
    disc = fd * fd - dd * (yc * yc - l * l)
    t = (-fd - np.sqrt(np.maximum(disc, 0.0))) / np.maximum(dd, 1e-300)
    cx = t * x
    cy = yc + t * dy
    s = np.arctan2(cx, cy)
    tau = (l / params.v_evader) * (1.0 - 1.0 / np.maximum(t, 1e-300))
    tau_s = params.b * cy / (params.v_pursuer * np.maximum(cx, 1e-300))
    region_one = (
        (disc >= -1e-12 * (fd * fd + 1.0))
        & (t >= 1.0 - 1e-12)
        & (s <= params.S + 1e-12)
        & (tau <= tau_s + 1e-12)
    )
    return region_one | (x <= 0) | (x * x + y * y < l * l)


def _rotation_payoff(
    p: np.ndarray, heading: np.ndarray, params: GameParams, sigma_max: float, step: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Payoff sigma_exit + V(exit) for quadrant-1 states p (N, 2) and world headings (N, K).

    The DDR rotates clockwise at Vp/b; the evader runs at Ve along ``heading``. The reduced state at time
    sigma is R(omega sigma) (p + sigma Ve d), R the CCW rotation (phi decreases as the DDR turns right).
    """
    w0, ve, l = params.omega_max, params.v_evader, params.l
    dx, dy = ve * np.cos(heading), ve * np.sin(heading)
    px = p[:, 0][:, None]
    py = p[:, 1][:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        sig = np.arange(0.0, sigma_max + step, step)
        c, s = np.cos(w0 * sig), np.sin(w0 * sig)
        ex = px[..., None] + sig * dx[..., None]
        ey = py[..., None] + sig * dy[..., None]
        out = _exit_mask(c * ex - s * ey, s * ex + c * ey, params)
        out[..., 0] = False
        found = out.any(axis=-1)
        k = np.argmax(out, axis=-1)
        hi = np.where(found, sig[k], sigma_max)
        lo = np.where(found, sig[np.maximum(k - 1, 0)], sigma_max)
        for _ in range(26):
            mid = 0.5 * (lo + hi)
            cm, sm = np.cos(w0 * mid), np.sin(w0 * mid)
            exm, eym = px + mid * dx, py + mid * dy
            inside = _exit_mask(cm * exm - sm * eym, sm * exm + cm * eym, params)
            hi = np.where(inside, mid, hi)
            lo = np.where(inside, lo, mid)
        ch, sh = np.cos(w0 * hi), np.sin(w0 * hi)
        exh, eyh = px + hi * dx, py + hi * dy
        xe, ye = ch * exh - sh * eyh, sh * exh + ch * eyh
    captured = xe * xe + ye * ye < l * l
    crossed_axis = (xe <= 0) & ~captured
    q_exit = np.stack([np.where(crossed_axis, 0.0, xe), ye], axis=-1)
    v_exit = straight_region_value(q_exit, params)
    v_exit = np.where(captured, 0.0, v_exit)
    payoff = np.where(found, hi + np.nan_to_num(v_exit, nan=0.0), np.inf)
    return payoff, hi, q_exit


def rotation_phase_value(
    reduced_state: np.ndarray,
    params: GameParams,
    *,
    coarse: int = 72,
    zoom: int = 9,
    levels: int = 7,
    step: float = 0.04,
    chunk: int = 64,
    guess: np.ndarray | None = None,
    window: float = 0.05,
) -> RotationPhaseSolution:
    """V in R_R for quadrant-1 states (N, 2): max over the evader's straight world headings (see module doc).

    A coarse grid of ``coarse`` headings, then ``levels`` zooms of ``zoom`` headings around the best (each
    shrinking the bracket ``(zoom - 1)/2``-fold: 4**7 ~ 1.6e4 from 5 deg, i.e. ~5e-6 rad). ``guess`` (N,)
    restricts the first grid to ``guess +- window`` (a warm start for an evader that replans every step); a
    maximum found on the window's edge triggers the full search for that state.
    """
    p = np.atleast_2d(np.asarray(reduced_state, dtype=float))
    n = p.shape[0]
    if guess is not None:
        g = np.broadcast_to(np.asarray(guess, dtype=float), (n,))
        sol = _search_headings(
            p, params, g[:, None] + np.linspace(-window, window, 9), zoom, levels, step, chunk
        )
        edge = np.abs(np.angle(np.exp(1j * (sol.evader_heading - g)))) > window * 0.99
        if np.any(edge):
            full = rotation_phase_value(p[edge], params, coarse=coarse, zoom=zoom, levels=levels, step=step)
            for name in ("value", "evader_heading", "exit_time", "exit_state"):
                getattr(sol, name)[edge] = getattr(full, name)
        return sol
    grid = np.linspace(-np.pi, np.pi, coarse, endpoint=False)
    return _search_headings(p, params, np.broadcast_to(grid, (n, coarse)), zoom, levels, step, chunk)


def _search_headings(
    p: np.ndarray, params: GameParams, grid_all: np.ndarray, zoom: int, levels: int, step: float, chunk: int
) -> RotationPhaseSolution:
    """Grid search over candidate headings (N, K), then repeated zooms around the best candidate."""
    n = p.shape[0]
    # Under rotation phi falls at least at Vp/b - Ve/l > 0 (Lemma 4): a bound on the time to exit.
    phi0 = np.arctan2(p[:, 0], p[:, 1])
    sigma_bound = (phi0 + 0.05) / (params.omega_max - params.v_evader / params.l) + 0.2
    values = np.empty(n)
    headings = np.empty(n)
    exit_times = np.empty(n)
    exit_states = np.empty((n, 2))
    offsets = np.linspace(-1.0, 1.0, zoom)
    for start in range(0, n, chunk):
        pc = p[start : start + chunk]
        m = pc.shape[0]
        rows = np.arange(m)
        grid = grid_all[start : start + chunk]
        width = grid[:, 1] - grid[:, 0]
        sigma_max = float(np.max(sigma_bound[start : start + chunk]))
        pay, t_c, q_c = _rotation_payoff(pc, grid, params, sigma_max, step)
        pick = np.argmax(pay, axis=1)
        best, best_pay = grid[rows, pick], pay[rows, pick]
        best_t, best_q = t_c[rows, pick], q_c[rows, pick]
        for _ in range(levels):
            cand = best[:, None] + width[:, None] * offsets
            pay, t_c, q_c = _rotation_payoff(pc, cand, params, sigma_max, step)
            pick = np.argmax(pay, axis=1)
            better = pay[rows, pick] > best_pay
            best = np.where(better, cand[rows, pick], best)
            best_pay = np.where(better, pay[rows, pick], best_pay)
            best_t = np.where(better, t_c[rows, pick], best_t)
            best_q = np.where(better[:, None], q_c[rows, pick], best_q)
            width = width * 2.0 / (zoom - 1)
        values[start : start + m] = best_pay
        headings[start : start + m] = np.mod(best + np.pi, 2 * np.pi) - np.pi
        exit_times[start : start + m] = best_t
        exit_states[start : start + m] = best_q
    return RotationPhaseSolution(values, headings, exit_times, exit_states)


def game_value(x: np.ndarray | float, y: np.ndarray | float, params: GameParams | None = None) -> np.ndarray:
    """Optimal capture time of the feedback game from the reduced-space state (x, y); vectorized.

    Zero inside the capture circle (r < l) and on it along the usable part. The benchmark's yardstick:
    regret = capture time - value.
    """
    params = params or GameParams()
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("game_value: x and y must be finite")
    xb, yb = np.broadcast_arrays(x, y)
    q = np.abs(np.stack([xb, yb], axis=-1)).reshape(-1, 2)
    out = straight_region_value(q, params)
    inside = np.hypot(q[:, 0], q[:, 1]) < params.l
    out[inside] = 0.0
    todo = np.isnan(out)
    if np.any(todo):
        out[todo] = rotation_phase_value(q[todo], params).value
    return out.reshape(xb.shape)


def optimal_evader_direction(
    reduced_state: np.ndarray,
    params: GameParams,
    back_side: np.ndarray | bool | None = None,
    guess: np.ndarray | None = None,
    use_table: bool = True,
) -> np.ndarray:
    """Isaacs' optimal evader heading as a reduced-frame unit vector, for states (N, 2).

    Along the gradient of the value: in Region I the straight path's (sin s, cos s) (Lemma 7); on the US
    atan(b/y) off the line of sight (the sliding surface's best escape); in R_R the maximizing world
    heading of ``rotation_phase_value``. ``back_side`` tells, for states on the dispersal surface y = 0,
    whether the pursuer treats the evader as behind it (it turned to face it with its back). ``guess``
    (N, 2), a reduced-frame direction near the answer, warm-starts the R_R search. With ``use_table`` the R_R
    heading is interpolated from ``rotation_phase_table`` where that is trustworthy (exact search elsewhere).
    """
    q = np.atleast_2d(np.asarray(reduced_state, dtype=float))
    folded, sx, sy = partition.fold_to_first_quadrant(q)
    if back_side is not None:
        sy = np.where(q[:, 1] == 0, np.where(np.asarray(back_side), -1.0, 1.0), sy)
    out = np.full(q.shape, np.nan)
    s, _ = partition.straight_characteristic(folded, params)
    region_one = partition.in_region_one(folded, params)
    out[region_one] = np.stack([np.sin(s[region_one]), np.cos(s[region_one])], axis=-1)
    on_us = (folded[:, 0] == 0) & (folded[:, 1] >= params.y_c)
    psi = np.arctan2(params.b, folded[on_us, 1])
    out[on_us] = np.stack([np.sin(psi), np.cos(psi)], axis=-1)
    rest = ~(region_one | on_us) & (np.hypot(folded[:, 0], folded[:, 1]) >= params.l)
    if np.any(rest) and use_table:
        idx = np.flatnonzero(rest)
        _, h, ok = rotation_phase_table(params).lookup(folded[idx])
        out[idx[ok]] = np.stack([np.cos(h[ok]), np.sin(h[ok])], axis=-1)
        rest[idx[ok]] = False
    if np.any(rest):
        g = None
        if guess is not None:
            gd = np.atleast_2d(np.asarray(guess, dtype=float))[rest]
            g = np.arctan2(sy[rest] * gd[:, 1], sx[rest] * gd[:, 0])
        h = rotation_phase_value(folded[rest], params, guess=g).evader_heading
        out[rest] = np.stack([np.cos(h), np.sin(h)], axis=-1)
    inside = np.hypot(folded[:, 0], folded[:, 1]) < params.l
    out[inside] = (0.0, 1.0)  # captured already: any direction
    return np.stack([sx * out[:, 0], sy * out[:, 1]], axis=-1)


# --- a cached table of the R_R solution, for evaders that replan every step ---------------------------------

_TABLE_VERSION = 1


@dataclass(frozen=True)
class RotationPhaseTable:
    """The R_R solution (value and optimal world heading, quadrant-1 fold) on a polar grid (r, phi).

    Cells that touch R_S or the capture circle hold NaN; ``lookup`` reports where bilinear interpolation is
    trustworthy (all four corners in R_R and their headings within ``max_spread`` rad of each other), so that
    callers fall back to the exact search elsewhere.
    """

    r: np.ndarray
    phi: np.ndarray
    value: np.ndarray
    heading: np.ndarray

    def lookup(self, folded: np.ndarray, max_spread: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interpolated (value, heading, ok) for quadrant-1 states (N, 2)."""
        q = np.atleast_2d(folded)
        r = np.hypot(q[:, 0], q[:, 1])
        phi = np.arctan2(q[:, 0], q[:, 1])
        i = np.clip(np.searchsorted(self.r, r) - 1, 0, len(self.r) - 2)
        j = np.clip(np.searchsorted(self.phi, phi) - 1, 0, len(self.phi) - 2)
        fr = (r - self.r[i]) / (self.r[i + 1] - self.r[i])
        fp = (phi - self.phi[j]) / (self.phi[j + 1] - self.phi[j])
        inside = (r >= self.r[0]) & (r <= self.r[-1])
        corners = [(i, j, (1 - fr) * (1 - fp)), (i + 1, j, fr * (1 - fp)), (i, j + 1, (1 - fr) * fp),
                   (i + 1, j + 1, fr * fp)]
        v = np.zeros(len(q))
        c = np.zeros(len(q))
        s = np.zeros(len(q))
        h0 = self.heading[i, j]
        spread = np.zeros(len(q))
        for a, b, w in corners:
            h = self.heading[a, b]
            v += w * self.value[a, b]
            c += w * np.cos(h)
            s += w * np.sin(h)
            spread = np.maximum(spread, np.abs(np.angle(np.exp(1j * (h - h0)))))
        ok = inside & np.isfinite(v) & np.isfinite(c) & (spread <= max_spread)
        return v, np.arctan2(s, c), ok


def _table_path(params: GameParams, nr: int, nphi: int, r_max: float) -> str:
    import hashlib
    import os

    key = f"{_TABLE_VERSION}:{params.v_pursuer!r}:{params.v_evader!r}:{params.b!r}:{params.l!r}:{nr}:{nphi}:{r_max!r}"
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    root = os.environ.get("PURSUIT_ENV_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "pursuit_env"))
    return os.path.join(root, f"rotation_phase_{digest}.npz")


_TABLES: dict[tuple, RotationPhaseTable] = {}


def rotation_phase_table(
    params: GameParams, *, nr: int = 90, nphi: int = 91, r_max: float = 12.0
) -> RotationPhaseTable:
    """The R_R table for ``params``, computed once (tens of seconds) and cached in memory and on disk
    (``$PURSUIT_ENV_CACHE`` or ``~/.cache/pursuit_env``)."""
    import os
    import tempfile

    key = (params, nr, nphi, r_max)
    if key in _TABLES:
        return _TABLES[key]
    path = _table_path(params, nr, nphi, r_max)
    table = None
    if os.path.exists(path):
        try:
            with np.load(path) as data:
                table = RotationPhaseTable(data["r"], data["phi"], data["value"], data["heading"])
        except (OSError, KeyError, ValueError):
            table = None
    if table is None:
        r = params.l * np.geomspace(1.0, r_max / params.l, nr)
        phi = np.linspace(0.0, np.pi / 2, nphi)
        rr, pp = np.meshgrid(r, phi, indexing="ij")
        q = np.stack([rr * np.sin(pp), rr * np.cos(pp)], axis=-1).reshape(-1, 2)
        rotate = partition.classify(q, params) == partition.REGION_ROTATE
        value = np.full(len(q), np.nan)
        heading = np.full(len(q), np.nan)
        sol = rotation_phase_value(q[rotate], params)
        value[rotate] = sol.value
        heading[rotate] = sol.evader_heading
        table = RotationPhaseTable(r, phi, value.reshape(nr, nphi), heading.reshape(nr, nphi))
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".npz")
        os.close(fd)
        np.savez(tmp, r=table.r, phi=table.phi, value=table.value, heading=table.heading)
        os.replace(tmp, path)
    _TABLES[key] = table
    return table
