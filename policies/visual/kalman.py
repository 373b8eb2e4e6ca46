"""The visual pursuer's filter: a constant-velocity Kalman filter of the evader in the pursuer's odometry frame.

Not in the paper: Algorithm 1 (Sec. 4) applies Theorem 1 to each frame's trifocal estimate (Eqs. 24-29) as it is.
Here those estimates are fused in the frame of the pursuer's own dead reckoning (its commanded wheel speeds, Eq. 3:
no ground truth), which smooths the bearing the sampled-data law needs (docs/visual.md, "Filter"). Plain floats:
this runs every frame (``policies.visual.tracking``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pursuit_env.sensing.config import REALISTIC

# --------------------------------------------------------------------------------------------------
# Filter: constant-velocity Kalman filter of the evader in the pursuer's odometry frame
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FilterConfig:
    """Kalman filter of the evader's position in the odometry frame (docs/visual.md, "Filter"; docs/filter.md).

    Attributes:
        accel_density: white-acceleration spectral density q (m^2/s^3) of the evader's constant-velocity
            model (a heading change of the unpredictable evader, ~0.25 m/s every ~0.5 s, is q ~ 0.1).
        range_gain: radial measurement std = range_gain * sigma_b * r^2 / pattern width (depth from the
            pattern's angular size), or range_gain times the pattern fit's own radial std (``fit_covariance``).
        bearing_gain: lateral measurement std = bearing_gain * sigma_b * r (or times the fit's own lateral std).
        gate: Mahalanobis distance (chi, 2 DOF) beyond which a measurement is rejected.
        max_rejections: consecutive rejections after which the filter restarts from the measurement.
        odometry_std: relative std of each wheel encoder's reading per step (``OdometryNoise.encoder_std``).
        slip: largest relative wheel slip per step (``OdometryNoise.slip``: true speed = reading x 1 - U(0, slip)).
            With either > 0 the filter's position noise grows by the dead reckoning's own error each step
            (``odometry_process_noise``): the pursuer's pose error, a random walk in distance travelled and
            angle turned, moves every later measurement of the evader in the odometry frame.
        slip_bias: remove the expected slip (slip / 2) from the dead reckoning; what remains of the slip is
            its spread (variance slip^2 / 12 instead of the second moment slip^2 / 3).
        fit_covariance: measurement covariance of estimator "pattern" from the fit's own Gauss-Newton
            covariance sigma_b^2 (J^T J)^-1 over the markers seen, instead of the trifocal r^2 / size model.

    The defaults were tuned on the Sec. 6.2/6.3 games at 0.5 px (docs/visual.md): a small q and generous
    measurement stds smooth the bearing over ~0.3 s, which is what the sampled-data law needs (each step it
    rotates by the estimated angle to the axis, so bearing jitter of d rad costs b d / dt of forward speed).
    The odometry terms are 0 and off by default (exact dead reckoning, the ideal world's);
    ``realistic_filter_config()`` matches the realistic sensing's odometry.
    """

    accel_density: float = 0.03
    range_gain: float = 2.0
    bearing_gain: float = 2.0
    gate: float = 8.0
    max_rejections: int = 5
    odometry_std: float = 0.0
    slip: float = 0.0
    slip_bias: bool = False
    fit_covariance: bool = False

    def __post_init__(self) -> None:
        for name in ("accel_density", "range_gain", "bearing_gain", "gate"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"FilterConfig.{name} must be a positive finite number, got {value!r}")
        if isinstance(self.max_rejections, bool) or not isinstance(self.max_rejections, int) or self.max_rejections < 1:
            raise ValueError(f"FilterConfig.max_rejections must be a positive int, got {self.max_rejections!r}")
        for name, upper in (("odometry_std", 1.0), ("slip", 0.5)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0.0 <= value <= upper):
                raise ValueError(f"FilterConfig.{name} must be a number in [0, {upper:g}], got {value!r}")
        for name in ("slip_bias", "fit_covariance"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"FilterConfig.{name} must be True or False, got {getattr(self, name)!r}")

    @property
    def odometry_variance(self) -> float:
        """Relative variance rho of one wheel's dead-reckoned travel per step: its error is travel x
        (encoder error + slip - removed bias), with variance travel^2 rho (0: exact odometry)."""
        slip2 = self.slip * self.slip / (12.0 if self.slip_bias else 3.0)
        return self.odometry_std * self.odometry_std + slip2

    @property
    def slip_correction(self) -> float:
        """Factor on the encoder readings in the dead reckoning: 1 - slip / 2 with ``slip_bias``, else 1."""
        return 1.0 - 0.5 * self.slip if self.slip_bias else 1.0


def realistic_filter_config(**options: Any) -> FilterConfig:
    """The ``FilterConfig`` matching the realistic sensing's odometry (``Sensing.preset("realistic").odometry``:
    encoder_std 0.01, slip 0.03), with the expected slip removed and, for estimator "pattern", the fit's own
    measurement covariance; ``options`` change any field. Pair it with ``VisualPursuer(latency_frames=1)``, the
    preset's latency (docs/filter.md)."""
    values: dict[str, Any] = {
        "odometry_std": REALISTIC.odometry.encoder_std,
        "slip": REALISTIC.odometry.slip,
        "slip_bias": True,
        "fit_covariance": True,
    }
    values.update(options)
    return FilterConfig(**values)


class EvaderFilter:
    """Constant-velocity Kalman filter of the evader's odometry-frame position p and velocity v.

    The measurement is the trifocal estimate (x, y) in the reduced frame mapped to the odometry frame
    through the pursuer's dead-reckoned pose, with a covariance that is diagonal along / across the line
    of sight (std ``sigma_r``, ``sigma_t``). Plain floats, in 2x2 blocks (P = [[A, B], [B^T, C]] for
    position/velocity): for a 4-state filter that is several times cheaper than numpy calls.
    """

    def __init__(self, config: FilterConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self.initialized = False
        self._x = [0.0, 0.0, 0.0, 0.0]
        self._A = (1.0, 0.0, 0.0, 1.0)  # position block, row-major (a11, a12, a21, a22)
        self._B = (0.0, 0.0, 0.0, 0.0)  # position-velocity block
        self._C = (1.0, 0.0, 0.0, 1.0)  # velocity block
        self.rejections = 0

    def start(self, p: tuple[float, float], pos_cov: tuple[float, float, float, float], v_std: float) -> None:
        """Start at position ``p`` with covariance ``pos_cov`` (row-major 2x2), velocity 0 +- ``v_std``."""
        self._x = [float(p[0]), float(p[1]), 0.0, 0.0]
        self._A = tuple(float(c) for c in pos_cov)
        self._B = (0.0, 0.0, 0.0, 0.0)
        self._C = (v_std * v_std, 0.0, 0.0, v_std * v_std)
        self.initialized = True
        self.rejections = 0

    def predict(self, dt: float) -> None:
        """x <- F x, P <- F P F^T + Q for F = [[I, dt I], [0, I]] and white acceleration q."""
        if not self.initialized:
            return
        q = self.config.accel_density
        q11, q12, q22 = q * dt**3 / 3.0, q * dt**2 / 2.0, q * dt
        x = self._x
        x[0] += dt * x[2]
        x[1] += dt * x[3]
        a11, a12, a21, a22 = self._A
        b11, b12, b21, b22 = self._B
        c11, c12, c21, c22 = self._C
        dt2 = dt * dt
        self._A = (
            a11 + dt * (b11 + b11) + dt2 * c11 + q11,
            a12 + dt * (b12 + b21) + dt2 * c12,
            a21 + dt * (b21 + b12) + dt2 * c21,
            a22 + dt * (b22 + b22) + dt2 * c22 + q11,
        )
        self._B = (b11 + dt * c11 + q12, b12 + dt * c12, b21 + dt * c21, b22 + dt * c22 + q12)
        self._C = (c11 + q22, c12, c21, c22 + q22)

    def update(self, z: tuple[float, float], R: tuple[float, float, float, float]) -> bool:
        """Fuse a position measurement z with covariance R (row-major 2x2); False if it fell outside the gate."""
        x = self._x
        i0, i1 = z[0] - x[0], z[1] - x[1]
        a11, a12, a21, a22 = self._A
        s11, s12, s21, s22 = a11 + R[0], a12 + R[1], a21 + R[2], a22 + R[3]
        det = s11 * s22 - s12 * s21
        if not det > 0.0:
            self.rejections += 1
            return False
        n11, n12, n21, n22 = s22 / det, -s12 / det, -s21 / det, s11 / det  # S^-1
        d2 = i0 * (n11 * i0 + n12 * i1) + i1 * (n21 * i0 + n22 * i1)
        if d2 > self.config.gate**2:
            self.rejections += 1
            return False
        b11, b12, b21, b22 = self._B
        c11, c12, c21, c22 = self._C
        # K = P[:, :2] S^-1: position rows A S^-1, velocity rows B^T S^-1
        k11, k12 = a11 * n11 + a12 * n21, a11 * n12 + a12 * n22
        k21, k22 = a21 * n11 + a22 * n21, a21 * n12 + a22 * n22
        k31, k32 = b11 * n11 + b21 * n21, b11 * n12 + b21 * n22
        k41, k42 = b12 * n11 + b22 * n21, b12 * n12 + b22 * n22
        x[0] += k11 * i0 + k12 * i1
        x[1] += k21 * i0 + k22 * i1
        x[2] += k31 * i0 + k32 * i1
        x[3] += k41 * i0 + k42 * i1
        # P <- P - K P[:2, :], symmetrized
        A11, A12 = a11 - (k11 * a11 + k12 * a21), a12 - (k11 * a12 + k12 * a22)
        A21, A22 = a21 - (k21 * a11 + k22 * a21), a22 - (k21 * a12 + k22 * a22)
        B11, B12 = b11 - (k11 * b11 + k12 * b21), b12 - (k11 * b12 + k12 * b22)
        B21, B22 = b21 - (k21 * b11 + k22 * b21), b22 - (k21 * b12 + k22 * b22)
        T11, T12 = b11 - (k31 * a11 + k32 * a21), b21 - (k31 * a12 + k32 * a22)  # (B^T - K_v A) rows
        T21, T22 = b12 - (k41 * a11 + k42 * a21), b22 - (k41 * a12 + k42 * a22)
        C11, C12 = c11 - (k31 * b11 + k32 * b21), c12 - (k31 * b12 + k32 * b22)
        C21, C22 = c21 - (k41 * b11 + k42 * b21), c22 - (k41 * b12 + k42 * b22)
        h = 0.5
        self._A = (A11, h * (A12 + A21), h * (A12 + A21), A22)
        self._B = (h * (B11 + T11), h * (B12 + T21), h * (B21 + T12), h * (B22 + T22))
        self._C = (C11, h * (C12 + C21), h * (C12 + C21), C22)
        self.rejections = 0
        return True

    def add_position_noise(self, Q: tuple[float, float, float, float]) -> None:
        """P's position block += Q (row-major 2x2): a random displacement of the evader in the filter's frame
        (the odometry's own error, ``odometry_process_noise``)."""
        if not self.initialized:
            return
        a11, a12, a21, a22 = self._A
        self._A = (a11 + Q[0], a12 + Q[1], a21 + Q[2], a22 + Q[3])

    def predicted_position(self, horizon: float) -> tuple[float, float]:
        """Position predicted ``horizon`` s ahead, p + horizon v (the state is not changed)."""
        x = self._x
        return x[0] + horizon * x[2], x[1] + horizon * x[3]

    @property
    def position(self) -> tuple[float, float]:
        return self._x[0], self._x[1]

    @property
    def position_covariance(self) -> tuple[float, float, float, float]:
        """The position block of P, row-major 2x2 (plain floats, for the per-step paths)."""
        return self._A

    @property
    def x(self) -> np.ndarray:
        """State (p_x, p_y, v_x, v_y)."""
        return np.array(self._x)

    @property
    def P(self) -> np.ndarray:
        """Covariance (4, 4) of the state."""
        a, b, c = (np.array(m).reshape(2, 2) for m in (self._A, self._B, self._C))
        return np.block([[a, b], [b.T, c]])


def line_of_sight_covariance(c: float, s: float, sigma_r: float, sigma_t: float) -> tuple[float, float, float, float]:
    """Row-major 2x2 covariance with std sigma_r along the unit vector (c, s) and sigma_t across it."""
    a, b = sigma_r * sigma_r, sigma_t * sigma_t
    off = (a - b) * c * s
    return a * c * c + b * s * s, off, off, a * s * s + b * c * c


def odometry_process_noise(
    u1: float, u2: float, dt: float, b: float, heading: float, dx: float, dy: float, rel_var: float
) -> tuple[float, float, float, float]:
    """Row-major 2x2 covariance of the evader's apparent displacement in the odometry frame over one step of
    dead reckoning with wheel speeds (u1, u2) (Eq. 3) whose travel has relative variance ``rel_var`` per wheel.

    Wheel i's travel error e_i has variance v_i = (u_i dt)^2 rel_var; the pose error it leaves is ds = (e1 + e2) / 2
    along the heading h and dtheta = (e2 - e1) / (2 b). Every later measurement is mapped through that pose, so the
    evader, at (dx, dy) from the pursuer, appears displaced by ds h + dtheta J (dx, dy) (J: rotation by +90 deg):
    Q = var(ds) h h^T + var(dtheta) n n^T + cov(ds, dtheta) (h n^T + n h^T) with n = J (dx, dy)."""
    v1, v2 = (u1 * dt) ** 2 * rel_var, (u2 * dt) ** 2 * rel_var
    vs, vt, cst = 0.25 * (v1 + v2), 0.25 * (v1 + v2) / (b * b), 0.25 * (v2 - v1) / b
    hx, hy = math.cos(heading), math.sin(heading)
    nx, ny = -dy, dx
    q11 = vs * hx * hx + vt * nx * nx + 2.0 * cst * hx * nx
    q22 = vs * hy * hy + vt * ny * ny + 2.0 * cst * hy * ny
    q12 = vs * hx * hy + vt * nx * ny + cst * (hx * ny + nx * hy)
    return q11, q12, q12, q22
