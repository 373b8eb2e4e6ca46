"""The value of the game: the optimal capture time from a reduced-space state (Isaacs; Ruiz et al. 2013).

Method of characteristics, in retro-time from the usable part:

* **Region I** (straight phase only): the straight family of Eq. 11 (s for S) is inverted in closed form
  (``partition.straight_characteristic``): V = tau.
* **Universal surface** (x = 0, y >= y_c): a sliding surface. Keeping the evader dead ahead costs the DDR
  the turn rate the evader's sideways speed forces; the evader's best is to run at atan(b/y) off the line of
  sight, so dV/dy = 1/(Vp - Ve sqrt(1 + b^2/y^2)) with V(0, y_c) = l/Ve (the focal point of Region I).
  The integral has a closed form (``universal_surface_value``), exact to rounding at every y.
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

The max over d is a 1-D search (coarse grid + zooms) and the exit a marched root (steps of 0.04 b/Vp, then
bisection to ~1e-9 s), so the exact path is exact to about 1e-6 s and costs 1-4 ms per R_R state.
``game_value(..., method="fast")`` interpolates R_R from a cached boundary-fitted table instead
(`pursuit_env.game.value_table`; |error| < ``FAST_ERROR_BOUND`` = 3e-4 s for the defaults, millions of states
per second) with the same closed forms everywhere else; ``method="auto"`` (the default) takes it for calls with
at least ``AUTO_FAST_MIN_STATES`` R_R states. Tables are cached on disk through `pursuit_env.game.cache`
(versioned keys, checksums, spot checks against the exact search, atomic writes).

**Domain.** This structure (Theorem 1's partition, the US as a sliding surface that closes in from y_c) holds
where ``GameParams.closed_form_value``: rho_v^2 (1 + rho_v^2 rho_d^2) < 1, i.e. the sliding limit
y* = b Ve / sqrt(Vp^2 - Ve^2) lies below y_c. Beyond it (b = l: Ve/Vp >= 0.786) the sliding mode cannot close
the distance on y_c < y < y*, the barrier reaches the y-axis at the focal point (Lemma 5) and the US integral
divides by Vp - Ve sqrt(1 + b^2/y^2) <= 0; every function here refuses those parameters with a
`ValueDomainError` (docs/value.md: why, and what the HJI grid solver says there).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pursuit_env.game import cache, partition
from pursuit_env.game import value_table as vt
from pursuit_env.params import GameParams


class ValueDomainError(ValueError):
    """The parameters lie outside the domain of the characteristics value (``GameParams.closed_form_value``)."""


def check_domain(params: GameParams, caller: str = "game_value") -> None:
    """Raise `ValueDomainError`, naming the condition and the numbers, unless ``params.closed_form_value``."""
    if not isinstance(params, GameParams):
        raise TypeError(f"{caller}: params must be a GameParams, got {type(params).__name__}")
    if params.closed_form_value:
        return
    rv, rd = params.rho_v, params.rho_d
    raise ValueDomainError(
        f"{caller}: the value by characteristics needs rho_v^2 (1 + rho_v^2 rho_d^2) < 1 "
        f"(GameParams.closed_form_value), here rho_v = Ve/Vp = {rv:.6g}, rho_d = b/l = {rd:.6g} give "
        f"{rv * rv * (1 + rv * rv * rd * rd):.6g}: the universal surface's sliding mode does not close the distance "
        f"between y_c = {params.y_c:.6g} and y* = {params.sliding_limit:.6g} (Vp <= Ve sqrt(1 + b^2/y^2) there) and "
        "the barrier reaches the y-axis (Lemma 5), so Theorem 1's structure does not hold (docs/value.md)"
    )


def _us_antiderivative(r: np.ndarray, params: GameParams) -> np.ndarray:
    """F with F'(r) = 1/(Vp - Ve sqrt(1 + b^2/r^2)) for r > y*, in closed form.

    With A = Vp^2 - Ve^2, c = y* = b Ve/sqrt(A), m = b Vp/sqrt(A) and u = sqrt(r^2 + b^2) (so u^2 - m^2 =
    r^2 - c^2), multiplying by the conjugate splits the integrand into Vp r^2/(A (r^2 - c^2)) and
    Ve r u/(A (r^2 - c^2)); the second is Ve u^2/(A (u^2 - m^2)) du. Both integrate to x + (k/2) ln((x-k)/(x+k)):
    F = [Vp (r + c/2 ln((r-c)/(r+c))) + Ve (u + m/2 ln((u-m)/(u+m)))] / A, with (u-m)/(u+m) written as
    (r-c)(r+c)/(u+m)^2 (no cancellation near r = c, no overflow at large r).
    """
    vp, ve, b = params.v_pursuer, params.v_evader, params.b
    a = (vp - ve) * (vp + ve)
    c = b * ve / np.sqrt(a)
    m = b * vp / np.sqrt(a)
    u = np.hypot(r, b)
    log_r = np.log((r - c) / (r + c))
    log_u = np.log((r - c) / (u + m)) + np.log((r + c) / (u + m))
    return (vp * (r + 0.5 * c * log_r) + ve * (u + 0.5 * m * log_u)) / a


def universal_surface_value(y: np.ndarray, params: GameParams) -> np.ndarray:
    """Value on the US at (0, y), y >= y_c: l/Ve + int_{y_c}^{y} dr / (Vp - Ve sqrt(1 + b^2/r^2)), in closed form.

    Below y_c on the axis the value is the Region I one, (y - l)/(Vp - Ve); the two meet at y_c. Far out
    V = y/(Vp - Ve) + const + O(1/y). Raises `ValueDomainError` outside ``params.closed_form_value``.
    """
    check_domain(params, "universal_surface_value")
    y = np.asarray(y, dtype=float)
    yc = params.y_c
    hi = np.maximum(y, yc)
    integral = _us_antiderivative(hi, params) - _us_antiderivative(np.asarray(yc), params)
    below = (y - params.l) / (params.v_pursuer - params.v_evader)
    return np.where(y >= yc, params.l / params.v_evader + integral, below)


def straight_region_value(reduced_state: np.ndarray, params: GameParams) -> np.ndarray:
    """Value in R_S (Region I and the US), quadrant-1 folded; NaN for states outside R_S."""
    q = np.abs(np.asarray(reduced_state, dtype=float))
    _, tau = partition.straight_characteristic(q, params)
    region_one = partition.in_region_one(q, params)
    on_us = (q[..., 0] == 0) & (q[..., 1] >= params.y_c)
    value = np.where(region_one, np.maximum(tau, 0.0), np.nan)  # tau rounds to -6e-16 on the usable part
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
    shrinking the bracket ``(zoom - 1)/2``-fold: 4**7 ~ 1.6e4 from 5 deg, i.e. ~5e-6 rad). The exit is marched
    at ``step`` times b/Vp (the time the DDR takes to rotate one radian), so the search is scale-free: with
    b = l = 0.01 m a fixed 0.04 s step would be 4 rad of rotation and miss exits. ``guess`` (N,)
    restricts the first grid to ``guess +- window`` (a warm start for an evader that replans every step); a
    maximum found on the window's edge triggers the full search for that state.
    """
    p = np.atleast_2d(np.asarray(reduced_state, dtype=float))
    n = p.shape[0]
    step_s = step * (params.b / params.v_pursuer)
    if guess is not None:
        g = np.broadcast_to(np.asarray(guess, dtype=float), (n,))
        sol = _search_headings(
            p, params, g[:, None] + np.linspace(-window, window, 9), zoom, levels, step_s, chunk
        )
        edge = np.abs(np.angle(np.exp(1j * (sol.evader_heading - g)))) > window * 0.99
        if np.any(edge):
            full = rotation_phase_value(p[edge], params, coarse=coarse, zoom=zoom, levels=levels, step=step)
            for name in ("value", "evader_heading", "exit_time", "exit_state"):
                getattr(sol, name)[edge] = getattr(full, name)
        return sol
    grid = np.linspace(-np.pi, np.pi, coarse, endpoint=False)
    return _search_headings(p, params, np.broadcast_to(grid, (n, coarse)), zoom, levels, step_s, chunk)


def _search_headings(
    p: np.ndarray, params: GameParams, grid_all: np.ndarray, zoom: int, levels: int, step: float, chunk: int
) -> RotationPhaseSolution:
    """Grid search over candidate headings (N, K), then repeated zooms around the best candidate (step in s)."""
    n = p.shape[0]
    # Under rotation phi falls at least at Vp/b - Ve/l > 0 (Lemma 4): a bound on the time to exit.
    phi0 = np.arctan2(p[:, 0], p[:, 1])
    sigma_bound = (phi0 + 0.05) / (params.omega_max - params.v_evader / params.l) + 0.2 * (params.b / params.v_pursuer)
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


METHODS = ("auto", "fast", "exact")
"""``game_value``'s methods: the closed forms everywhere but R_R, where "exact" searches and "fast" interpolates."""

AUTO_FAST_MIN_STATES = 1000
"""``method="auto"`` interpolates the R_R value from the table when a call has at least this many R_R states.

The exact search costs about 1-4 ms per R_R state; building the table (once per parameter set, then cached on
disk) 30-90 s. Below this many states a call is exact, so single states (the CLI, the league's and
reproduce's start values) keep the exact value bit for bit."""


def game_value(
    x: np.ndarray | float, y: np.ndarray | float, params: GameParams | None = None, *, method: str = "auto"
) -> np.ndarray:
    """Optimal capture time of the feedback game from the reduced-space state (x, y); vectorized.

    Zero inside the capture circle (r < l) and on it along the usable part. The benchmark's yardstick:
    regret = capture time - value.

    Args:
        x, y: reduced-space states (broadcast together), finite.
        params: the game; must satisfy ``params.closed_form_value`` (else `ValueDomainError`).
        method: "exact" (R_R by the heading search, about 1e-6 s), "fast" (R_R interpolated from
            ``value_table(params)``, built and cached on first use; error below ``FAST_ERROR_BOUND`` s for the
            defaults, docs/value.md for other parameters; >= 1e6 states/s), or "auto": "fast" when the call has
            at least ``AUTO_FAST_MIN_STATES`` R_R states, else "exact". Every method is exact (closed form) in
            R_S, on the axes' R_S part and inside the circle.
    """
    params = params or GameParams()
    if method not in METHODS:
        raise ValueError(f"game_value: method must be one of {METHODS}, got {method!r}")
    check_domain(params, "game_value")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("game_value: x and y must be finite")
    xb, yb = np.broadcast_arrays(x, y)
    q = np.abs(np.stack([xb, yb], axis=-1)).reshape(-1, 2)
    if method == "exact":
        out = straight_region_value(q, params)
        inside = np.hypot(q[:, 0], q[:, 1]) < params.l
        out[inside] = 0.0
        todo = np.isnan(out)
        if np.any(todo):
            out[todo] = rotation_phase_value(q[todo], params).value
        return out.reshape(xb.shape)
    return _fast_value(q, params, method).reshape(xb.shape)


def _fast_value(q: np.ndarray, params: GameParams, method: str) -> np.ndarray:
    """``game_value`` on folded states (N, 2) with the same R_S arithmetic as the exact path, R_R per method."""
    ax, ay = q[:, 0], q[:, 1]
    r = np.hypot(ax, ay)
    x_max, y_min, y_max = partition.region_one_box(params)
    # R_S lies in Region I's box or on the axis: the exact path's closed forms, evaluated there only.
    candidates = np.flatnonzero((ax == 0) | ((ax <= x_max) & (ay >= y_min) & (ay <= y_max)))
    out = np.full(len(q), np.nan)
    out[candidates] = straight_region_value(q[candidates], params)
    inside = r < params.l
    out[inside] = 0.0
    todo = np.isnan(out)
    n_todo = int(np.count_nonzero(todo))
    if n_todo == 0:
        return out
    if method == "fast" or n_todo >= AUTO_FAST_MIN_STATES:
        out[todo] = value_table(params).lookup(q[todo])
    else:
        out[todo] = rotation_phase_value(q[todo], params).value
    return out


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
    Raises `ValueDomainError` outside ``params.closed_form_value``.
    """
    check_domain(params, "optimal_evader_direction")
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

_TABLE_VERSION = 2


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


def _params_key(params: GameParams) -> dict[str, float]:
    return {name: float(getattr(params, name)) for name in ("v_pursuer", "v_evader", "b", "l")}


_TABLES: dict[tuple, RotationPhaseTable] = {}

SPOT_CHECKS = 4
"""Nodes of a table read from disk that are recomputed by the exact search and compared before it is used."""


def _spot_check(stored: dict[str, np.ndarray], exact_at: Callable[[np.ndarray], dict[str, np.ndarray]]) -> bool:
    """Whether ``SPOT_CHECKS`` random finite entries of a loaded table's flattened arrays ``stored`` match
    ``exact_at(indices)`` (angles modulo 2 pi) to 1e-9."""
    first = next(iter(stored.values()))
    finite = np.flatnonzero(np.isfinite(first))
    if len(finite) == 0:
        return False
    pick = np.random.default_rng().choice(finite, size=min(SPOT_CHECKS, len(finite)), replace=False)
    exact = exact_at(pick)
    for name, a in stored.items():
        diff = exact[name] - a[pick]
        if name == "heading":
            diff = np.angle(np.exp(1j * diff))
        if not np.all(np.abs(diff) <= 1e-9 * (1.0 + np.abs(exact[name]))):
            return False
    return True


def rotation_phase_table(
    params: GameParams, *, nr: int = 90, nphi: int = 91, r_max: float = 12.0
) -> RotationPhaseTable:
    """The R_R table for ``params``, computed once (tens of seconds) and cached in memory and on disk
    (``$PURSUIT_ENV_CACHE`` or ``~/.cache/pursuit_env``; `pursuit_env.game.cache`: keyed by the code version and
    the parameters, checksummed, written atomically; a file that fails validation or the spot check of
    ``SPOT_CHECKS`` entries against the exact search is rebuilt with a `CacheWarning`)."""
    check_domain(params, "rotation_phase_table")
    key = (params, nr, nphi, r_max)
    if key in _TABLES:
        return _TABLES[key]
    cache_key = {"kind": "rotation_phase", "version": _TABLE_VERSION, **_params_key(params), "nr": nr,
                 "nphi": nphi, "r_max": float(r_max)}
    path = cache.cache_path("rotation_phase", cache_key)
    r = params.l * np.geomspace(1.0, r_max / params.l, nr)
    phi = np.linspace(0.0, np.pi / 2, nphi)
    rr, pp = np.meshgrid(r, phi, indexing="ij")
    q = np.stack([rr * np.sin(pp), rr * np.cos(pp)], axis=-1).reshape(-1, 2)
    shapes = {"r": (nr,), "phi": (nphi,), "value": (nr, nphi), "heading": (nr, nphi)}
    data = cache.load(path, cache_key, shapes)
    if data is not None:
        ok = np.array_equal(data["r"], r) and np.array_equal(data["phi"], phi)

        def exact_at(k: np.ndarray) -> dict[str, np.ndarray]:
            sol = rotation_phase_value(q[k], params)
            return {"value": sol.value, "heading": sol.evader_heading}

        stored = {"value": data["value"].reshape(-1), "heading": data["heading"].reshape(-1)}
        ok = ok and _spot_check(stored, exact_at)
        if not ok:
            warnings.warn(f"ignoring cache file {path}: its grid or values do not match the exact search; rebuilding",
                          cache.CacheWarning, stacklevel=2)
            data = None
    if data is None:
        rotate = partition.classify(q, params) == partition.REGION_ROTATE
        value = np.full(len(q), np.nan)
        heading = np.full(len(q), np.nan)
        sol = rotation_phase_value(q[rotate], params)
        value[rotate] = sol.value
        heading[rotate] = sol.evader_heading
        data = {"r": r, "phi": phi, "value": value.reshape(nr, nphi), "heading": heading.reshape(nr, nphi)}
        cache.save(path, data, cache_key, strict=False)
    table = RotationPhaseTable(data["r"], data["phi"], data["value"], data["heading"])
    _TABLES[key] = table
    return table


# --- the fast path: a cached boundary-fitted table of the R_R value ------------------------------------------

VALUE_TABLE_VERSION = 1
"""Version of the fast path's table (construction and layout); part of its cache key."""

FAST_ERROR_BOUND = 3e-4
"""Bound (s) on |fast - exact| for the default table (``value_table``'s default sizes), tested on random and
near-surface states in tests/game/test_value_table.py; docs/value.md has the measured figures."""

_VALUE_TABLES: dict[tuple, vt.ValueTable] = {}


def _table_node_values(u: np.ndarray, phi: np.ndarray, r_bound: np.ndarray, params: GameParams) -> np.ndarray:
    """Exact W = V - r/(Vp - Ve) at the nodes (u < 1) of a value table, shape (len(u), len(phi)).

    Nodes on the US (phi = 0) take its closed form (V is continuous across it); nodes on the boundary (u = 0)
    are moved 1e-9 r_b into R_R, whose side of the TS, barrier and circle the table describes.
    """
    q = vt.node_states(u, phi, r_bound)
    on_boundary = u[:, None] == 0.0
    q = np.where(on_boundary[..., None], q * (1.0 + 1e-9), q)
    shape = q.shape[:2]
    q = q.reshape(-1, 2)
    r = np.hypot(q[:, 0], q[:, 1])
    v = np.empty(len(q))
    axis = np.broadcast_to(phi[None, :] == 0.0, shape).reshape(-1)
    v[axis] = universal_surface_value(r[axis], params)
    v[~axis] = rotation_phase_value(q[~axis], params).value
    return (v - r / (params.v_pursuer - params.v_evader)).reshape(shape)


def value_table(params: GameParams, *, n_u: int = 128, n_phi: int = 128) -> vt.ValueTable:
    """The fast path's `pursuit_env.game.value_table.ValueTable` for ``params``: built once (30-90 s for the
    default 154 x ~190 nodes, each an exact search) and cached in memory and on disk like
    ``rotation_phase_table`` (key: ``VALUE_TABLE_VERSION``, the parameters and the sizes; validated on load).

    The row u = 1 (r = infinity) is the linear extrapolation in 1/r from r = ``value_table.R_FAR`` times r_b.
    """
    check_domain(params, "value_table")
    for name, n in (("n_u", n_u), ("n_phi", n_phi)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 4:
            raise ValueError(f"value_table: {name} must be an integer >= 4, got {n!r}")
    key = (params, n_u, n_phi)
    if key in _VALUE_TABLES:
        return _VALUE_TABLES[key]
    phi = vt.phi_nodes(params, n_phi)
    phi_fine = vt.fine_phi(params)
    u = vt.u_nodes(n_u)
    cache_key = {"kind": "value_table", "version": VALUE_TABLE_VERSION, **_params_key(params), "n_u": n_u,
                 "n_phi": n_phi}
    path = cache.cache_path("value_table", cache_key)
    shapes = {"r_bound": phi.shape, "r_fine": phi_fine.shape, "w": (len(u), len(phi))}
    data = cache.load(path, cache_key, shapes)
    if data is not None:

        def exact_at(k: np.ndarray) -> dict[str, np.ndarray]:
            i, j = np.divmod(k, len(phi))
            w = [_table_node_values(u[[a]], phi[[b]], data["r_bound"][[b]], params)[0, 0]
                 for a, b in zip(i, j, strict=True)]
            return {"w": np.array(w)}

        ok = np.allclose(data["r_bound"], vt.boundary_radius(phi, params), rtol=1e-12, atol=0.0)
        ok = ok and np.allclose(data["r_fine"], vt.boundary_radius(phi_fine, params), rtol=1e-12, atol=0.0)
        ok = ok and _spot_check({"w": data["w"][:-1].reshape(-1)}, exact_at)
        if not ok:
            warnings.warn(f"ignoring cache file {path}: its boundary or values do not match the exact search; "
                          "rebuilding", cache.CacheWarning, stacklevel=2)
            data = None
    if data is None:
        r_bound = vt.boundary_radius(phi, params)
        w = np.empty((len(u), len(phi)))
        w[:-1] = _table_node_values(u[:-1], phi, r_bound, params)
        z_far = 1.0 / np.asarray(vt.R_FAR)
        far = _table_node_values(np.sqrt(1.0 - z_far), phi, r_bound, params)
        w[-1] = far[0] - z_far[0] * (far[1] - far[0]) / (z_far[1] - z_far[0])
        data = {"r_bound": r_bound, "r_fine": vt.boundary_radius(phi_fine, params), "w": w}
        cache.save(path, data, cache_key, strict=False)
    table = vt.ValueTable(params, u, phi, data["r_bound"], data["r_fine"], data["w"])
    _VALUE_TABLES[key] = table
    return table
