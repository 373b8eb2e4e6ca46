"""Tests of the 1D trifocal tensor estimator (paper Sec. 4, Eqs. 23-29), all from synthetic geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from pursuit_env.vision.trifocal import (
    MIN_POINTS_SVD,
    Pose,
    TrifocalEstimator,
    bearings_from_points,
    camera_matrix,
    design_matrix,
    estimate_pose_constrained,
    estimate_tensor_svd,
    is_degenerate,
    normalizing_transform,
    points_from_bearings,
    points_from_pixels,
    pose_from_center,
    poses_from_tensor,
    position_crb,
    project,
    resolve_twin,
    tensor_eq25,
    tensor_eq26,
    tensor_from_cameras,
    transfer,
    transfer_error,
    triangulate,
)

D_E, D_I = 1.0, 1.0
FX, U0 = 150.0, 320.0
HALF_FOV = math.atan(320.0 / 150.0)
C1, C2 = Pose(0.0, 0.0, D_I), Pose(0.0, 0.0, 0.0)


def random_pattern(rng: np.random.Generator, n: int = 10, size: float = 0.5) -> np.ndarray:
    """n markers with depth in a size x size square around the evader (0, d_e) (C2 frame)."""
    return rng.uniform(-size / 2, size / 2, (n, 2)) + [0.0, D_E]


def random_c3(rng: np.random.Generator, omni: bool) -> Pose:
    """C3 1-5 m from the evader in any direction; facing it (+-0.5 rad) or any heading (omni)."""
    r, a = rng.uniform(1.0, 5.0), rng.uniform(-np.pi, np.pi)
    x, y = r * math.sin(a), D_E + r * math.cos(a)
    heading = math.atan2(x, D_E - y) + (rng.uniform(-np.pi, np.pi) if omni else rng.uniform(-0.5, 0.5))
    return Pose.from_center(x, y, heading)


def views(X: np.ndarray, pose: Pose, omni: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1D points of X in C1, C2, C3, built the way a camera would: bearings or pixels (Eq. 23)."""
    out = []
    for p in (C1, C2, pose):
        t = bearings_from_points(project(X, p.phi3, p.tx3, p.ty3))
        if omni:
            out.append(points_from_bearings(t))
        else:
            assert np.all(np.abs(t) < HALF_FOV)
            out.append(points_from_pixels(U0 + FX * np.tan(t), FX, U0))
    return tuple(out)


def truth(pose: Pose) -> np.ndarray:
    """The evader centre (0, d_e) seen from C3: R(phi3) (0, d_e) + t3."""
    return project(np.array([[0.0, D_E]]), pose.phi3, pose.tx3, pose.ty3)[0]


# -- 1D points (Eq. 23) ------------------------------------------------------------------------------


def test_points_from_pixels_is_un_one_and_has_the_bearing() -> None:
    t = np.array([-1.0, -0.2, 0.0, 0.4, 1.1])
    p = points_from_pixels(U0 + FX * np.tan(t), FX, U0)
    np.testing.assert_allclose(p[:, 1], 1.0)  # ERRATA: [u_n, 1], not [u_n, 0]
    np.testing.assert_allclose(bearings_from_points(p), t, atol=1e-12)
    np.testing.assert_allclose(bearings_from_points(points_from_bearings(t)), t, atol=1e-15)
    assert p[4, 0] > 0  # right of the principal point = positive bearing
    with pytest.raises(ValueError, match="fx"):
        points_from_pixels([1.0], 0.0, U0)


def test_pose_is_relative_position_of_c2_origin() -> None:
    """t = -R C: C2's origin seen from C3 is at (tx3, ty3); C3's centre projects to the origin of C3."""
    pose = Pose.from_center(1.2, -0.7, 0.9)
    np.testing.assert_allclose(project(np.array([[0.0, 0.0]]), *vars(pose).values())[0], [pose.tx3, pose.ty3])
    np.testing.assert_allclose(project(np.array([[1.2, -0.7]]), *vars(pose).values())[0], [0, 0], atol=1e-15)
    # heading phi is CCW from +y: a camera at the origin with phi = +90 deg looks along -x
    assert bearings_from_points(project(np.array([[-1.0, 0.0]]), math.pi / 2, 0.0, 0.0))[0] == pytest.approx(
        0
    )
    assert pose_from_center(0.0, -D_I, 0.0) == (0.0, D_I)  # C1 = (phi1, tx1, ty1) = (0, 0, d_i)


# -- Tensor from geometry (Eqs. 24-26) --------------------------------------------------------------


def test_tensor_from_camera_matrices_is_eq26() -> None:
    rng = np.random.default_rng(1)
    M1, M2 = camera_matrix(0.0, 0.0, D_I), camera_matrix(0.0, 0.0, 0.0)
    for _ in range(20):
        p = random_c3(rng, omni=True)
        T = tensor_from_cameras(M1, M2, camera_matrix(p.phi3, p.tx3, p.ty3))
        np.testing.assert_allclose(T, tensor_eq26(p.phi3, p.tx3, p.ty3, D_I), atol=1e-12)
        assert T[1, 1, 0] == T[1, 1, 1] == 0.0  # T221 = T222 = 0


def test_eq25_holds_with_errata_t212_only() -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        p1, p3 = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
        T = tensor_from_cameras(camera_matrix(*p1), camera_matrix(0, 0, 0), camera_matrix(*p3))
        np.testing.assert_allclose(T, tensor_eq25(*p1, *p3), atol=1e-12)
        (phi1, tx1, _), (phi3, tx3, _) = p1, p3
        printed_t212 = tx3 * math.sin(phi1) - tx1 * math.cos(phi3)  # as printed in the paper
        assert abs(printed_t212 - T[1, 0, 1]) > 1e-6


@pytest.mark.parametrize("omni", [True, False])
def test_trifocal_constraint_eq24_holds(omni: bool) -> None:
    rng = np.random.default_rng(3)
    X = random_pattern(rng)
    p = random_c3(rng, omni)
    u, v, w = views(X, p, omni)
    T = tensor_eq26(p.phi3, p.tx3, p.ty3, D_I)
    assert np.max(np.abs(design_matrix(u, v, w) @ T.ravel())) < 1e-12
    assert np.max(np.abs(design_matrix(u, v, w[::-1]) @ T.ravel())) > 1e-3  # wrong matches fail it


def test_eq29_with_errata_sign_and_eq28_alpha() -> None:
    rng = np.random.default_rng(4)
    for _ in range(20):
        p = random_c3(rng, omni=True)
        x, y = p.evader_position(D_E)
        np.testing.assert_allclose([x, y], truth(p), atol=1e-12)
        printed_x = p.tx3 - math.sin(p.phi3) * D_E  # Eq. 29 as printed: wrong unless sin(phi3) = 0
        assert abs(printed_x - x) == pytest.approx(2 * abs(math.sin(p.phi3)) * D_E)
        alpha = rng.uniform(-3, 3)
        T = tensor_eq26(p.phi3, p.tx3, p.ty3, D_I) / alpha
        assert D_I / math.hypot(T[0, 0, 0], T[0, 0, 1]) == pytest.approx(abs(alpha))
        assert D_I * math.cos(p.phi3) / T[0, 0, 1] == pytest.approx(alpha)  # Eq. 28 where cos != 0


def test_poses_from_tensor_returns_pose_and_twin() -> None:
    rng = np.random.default_rng(5)
    X = random_pattern(rng)
    for _ in range(10):
        p = random_c3(rng, omni=True)
        for sign in (1.0, -1.0):
            a, b = poses_from_tensor(sign * tensor_eq26(p.phi3, p.tx3, p.ty3, D_I), D_I)
            true, twin = (a, b) if sign > 0 else (b, a)
            np.testing.assert_allclose(true.evader_position(D_E), truth(p), atol=1e-12)
            np.testing.assert_allclose(twin.evader_position(D_E), -truth(p), atol=1e-12)  # flips (x, y)
            # both fit Eq. 24 (the same camera up to sign) ...
            Tt = tensor_eq26(twin.phi3, twin.tx3, twin.ty3, D_I)
            np.testing.assert_allclose(Tt, -tensor_eq26(p.phi3, p.tx3, p.ty3, D_I), atol=1e-12)
            # ... and cheirality picks the true one from either
            w = project(X, p.phi3, p.tx3, p.ty3)
            for start in (true, twin):
                picked = resolve_twin(start, X, w)
                np.testing.assert_allclose(picked.evader_position(D_E), truth(p), atol=1e-12)


# -- Estimators, noise free --------------------------------------------------------------------------


@pytest.mark.parametrize("omni", [True, False], ids=["omni", "conventional"])
def test_svd_tensor_exact_noise_free(omni: bool) -> None:
    rng = np.random.default_rng(6)
    for _ in range(40):
        X = random_pattern(rng, n=int(rng.integers(7, 13)))
        p = random_c3(rng, omni)
        u, v, w = views(X, p, omni)
        for normalize in (True, False):
            T = estimate_tensor_svd(u, v, w, normalize=normalize)
            Tt = tensor_eq26(p.phi3, p.tx3, p.ty3, D_I)
            Tt /= np.linalg.norm(Tt)
            assert min(np.abs(T - Tt).max(), np.abs(T + Tt).max()) < 1e-9


@pytest.mark.parametrize("omni", [True, False], ids=["omni", "conventional"])
@pytest.mark.parametrize("method", ["svd", "constrained"])
@pytest.mark.parametrize("refine", [True, False])
def test_estimator_exact_noise_free_and_never_the_twin(omni: bool, method: str, refine: bool) -> None:
    rng = np.random.default_rng(7)
    est = TrifocalEstimator(D_E, D_I, method=method, refine=refine)
    for _ in range(60):
        X = random_pattern(rng, n=int(rng.integers(8, 13)), size=rng.uniform(0.3, 0.6))
        p = random_c3(rng, omni)
        u, v, w = views(X, p, omni)
        est.initialize(u, v)
        res = est.estimate(w)
        assert res.ok, res.reason
        assert not res.degenerate
        r = np.hypot(*truth(p))
        assert np.hypot(*(res.position - truth(p))) < 1e-9 * r
        assert abs(math.remainder(res.phi3 - p.phi3, 2 * math.pi)) < 1e-9
        assert res.transfer_error < 1e-9
        assert res.n_points == len(X)


@pytest.mark.parametrize("omni", [True, False], ids=["omni", "conventional"])
def test_fast_linear_path_equals_the_general_one_with_noise_and_missing_points(omni: bool) -> None:
    """The default per-frame path (constrained, linear, no E) against the general code, which also computes E."""
    rng = np.random.default_rng(17)
    fast = TrifocalEstimator(D_E, D_I, method="constrained", refine=False, report_transfer_error=False)
    general = TrifocalEstimator(D_E, D_I, method="constrained", refine=False)
    assert fast._fast and not general._fast
    for k in range(40):
        X = random_pattern(rng, n=9, size=0.5)
        u, v, w = views(X, random_c3(rng, omni), omni)
        w = w + rng.normal(0.0, 2e-3, w.shape)
        if k % 3 == 0:
            u = u.copy()
            u[int(rng.integers(9))] = np.nan  # a marker unusable from the auxiliary views
        if k % 2 == 0:
            w[rng.choice(9, 2, replace=False)] = np.nan  # markers missing in this frame
        fast.initialize(u, v)
        general.initialize(u, v)
        a, b = fast.estimate(w), general.estimate(w)
        assert a.ok and b.ok and a.n_points == b.n_points
        np.testing.assert_allclose([a.x, a.y, a.phi3, a.tx3, a.ty3], [b.x, b.y, b.phi3, b.tx3, b.ty3], atol=1e-10)
        assert math.isnan(a.transfer_error)
    w[:5] = np.nan
    assert not fast.estimate(w).ok and "markers visible" in fast.estimate(w).reason


def test_constrained_function_exact_and_missing_points_dropped() -> None:
    rng = np.random.default_rng(8)
    X = random_pattern(rng, n=10)
    p = random_c3(rng, omni=True)
    u, v, w = views(X, p, omni=True)
    q = estimate_pose_constrained(u, v, w, D_I)
    np.testing.assert_allclose(q.evader_position(D_E), truth(p), atol=1e-9)
    est = TrifocalEstimator(D_E, D_I, method="svd")
    est.initialize(u, v)
    w_missing = w.copy()
    w_missing[[1, 4]] = np.nan
    res = est.estimate(w_missing)
    assert res.ok and res.n_points == 8
    np.testing.assert_allclose(res.position, truth(p), atol=1e-9)
    w_missing[[0, 2]] = np.nan
    res = est.estimate(w_missing)  # 6 < 7: no exception in the loop, ok=False with a reason
    assert not res.ok and "6 markers" in res.reason and math.isnan(res.x)


# -- Failures, degenerate case (Algorithm 1) ---------------------------------------------------------


def test_too_few_points_raise_clear_value_error() -> None:
    rng = np.random.default_rng(9)
    X = random_pattern(rng, n=MIN_POINTS_SVD - 1)
    u, v, w = views(X, random_c3(rng, True), True)
    with pytest.raises(ValueError, match="at least 7 correspondences, got 6"):
        estimate_tensor_svd(u, v, w)
    with pytest.raises(ValueError, match="at least 4 points, got 3"):
        estimate_pose_constrained(u[:3], v[:3], w[:3], D_I)
    with pytest.raises(ValueError, match="at least 7 markers"):
        TrifocalEstimator(D_E, D_I, method="svd").initialize(u, v)
    with pytest.raises(ValueError, match="shape"):
        estimate_tensor_svd(u[:, :1], v, w)
    with pytest.raises(ValueError, match="d_e"):
        TrifocalEstimator(0.0, D_I)
    with pytest.raises(ValueError, match="method"):
        TrifocalEstimator(D_E, D_I, method="ransac")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="before initialize"):
        TrifocalEstimator(D_E, D_I).estimate(w)


@pytest.mark.parametrize("aux", ["C1", "C2"])
def test_degenerate_detector_fires_when_c3_is_an_auxiliary_view(aux: str) -> None:
    rng = np.random.default_rng(10)
    X = random_pattern(rng, n=10)
    base = C1 if aux == "C1" else C2
    for phi in (0.0, 0.3):  # same centre, same or another heading
        c3 = Pose.from_center(0.0, -D_I if aux == "C1" else 0.0, phi)
        assert (c3 == base) == (phi == 0.0)
        u, v, w = views(X, c3, omni=True)
        T = estimate_tensor_svd(u, v, w)
        assert is_degenerate(T, u, v, w)
        svd = TrifocalEstimator(D_E, D_I, method="svd")
        svd.initialize(u, v)
        res = svd.estimate(w)
        assert not res.ok and res.degenerate and "degenerate" in res.reason  # Algorithm 1: drive straight
        con = TrifocalEstimator(D_E, D_I, method="constrained")
        con.initialize(u, v)
        res = con.estimate(w)  # the known C1-C2 geometry removes the degeneracy
        assert res.ok and res.degenerate
        np.testing.assert_allclose(res.position, truth(c3), atol=1e-9)
    # a generic view is not degenerate
    u, v, w = views(X, random_c3(rng, True), omni=True)
    assert not is_degenerate(estimate_tensor_svd(u, v, w), u, v, w)


def test_transfer_error_detects_a_degenerate_tensor_not_a_wrong_pose() -> None:
    """ERRATA: an exact 7-point fit has E = 0 whatever its error."""
    rng = np.random.default_rng(11)
    X = random_pattern(rng, n=7, size=0.4)
    p = Pose.from_center(2.0, 3.0, 0.4)
    u, v, w = views(X, p, omni=True)
    w_noisy = points_from_bearings(bearings_from_points(w) + 0.01 * rng.standard_normal(7))
    T = estimate_tensor_svd(u, v, w_noisy)
    assert transfer_error(T, u, v, w_noisy) < 1e-9  # the 7 x 8 system is fitted exactly
    pose = resolve_twin(poses_from_tensor(T, D_I)[0], X, w_noisy)
    assert np.hypot(*(np.array(pose.evader_position(D_E)) - truth(p))) > 0.05  # yet the pose is off
    # transfer is consistent with Eq. 24 and undefined (NaN) for a degenerate tensor
    w_t = transfer(tensor_eq26(p.phi3, p.tx3, p.ty3, D_I), u, v, 2)
    np.testing.assert_allclose(np.abs(np.sum(w_t / np.linalg.norm(w_t, axis=1)[:, None] * w, axis=1)), 1.0)
    _, v0, w0 = views(X, Pose(0.2, 0.0, 0.0), omni=True)  # C3 at C2's centre, rotated
    assert np.all(np.isnan(transfer(tensor_eq26(0.2, 0.0, 0.0, D_I), v0, w0, 0)))
    assert not np.any(np.isnan(transfer(tensor_eq26(0.2, 0.0, 0.0, D_I), u, v0, 2)))


# -- Normalization, refinement, bound ----------------------------------------------------------------


def test_normalizing_transform_centres_and_scales() -> None:
    rng = np.random.default_rng(12)
    t = rng.uniform(0.9, 1.3, 12)
    H = normalizing_transform(points_from_bearings(t))
    q = points_from_bearings(t) @ H.T
    tau = q[:, 0] / q[:, 1]
    assert abs(np.mean(tau)) < 1e-12 and np.sqrt(np.mean(tau**2)) == pytest.approx(1.0)


def test_refinement_reaches_the_maximum_likelihood_estimate() -> None:
    """Gauss-Newton on (pose of C3, points) lands where scipy's least_squares does on the same cost."""
    rng = np.random.default_rng(13)
    X = random_pattern(rng, n=10, size=0.6)
    p = random_c3(rng, omni=True)
    u, v, w = (
        points_from_bearings(bearings_from_points(a) + 3e-3 * rng.standard_normal(10))
        for a in views(X, p, True)
    )

    def residuals(par: np.ndarray) -> np.ndarray:
        q, Xh = Pose(*par[:3]), par[3:].reshape(-1, 2)
        out = [
            bearings_from_points(project(Xh, *vars(c).values())) - bearings_from_points(o)
            for c, o in ((C1, u), (C2, v), (q, w))
        ]
        return np.angle(np.exp(1j * np.concatenate(out)))

    lin = estimate_pose_constrained(u, v, w, D_I, refine=False)
    x0 = np.concatenate([list(vars(lin).values()), triangulate(np.stack([u, v, w]), [C1, C2, lin]).ravel()])
    ref = Pose(*least_squares(residuals, x0, xtol=1e-15, ftol=1e-15, gtol=1e-15).x[:3])
    gn = estimate_pose_constrained(u, v, w, D_I, refine=True, iterations=8)
    np.testing.assert_allclose(gn.evader_position(D_E), ref.evader_position(D_E), atol=1e-6)
    assert np.hypot(*(np.array(lin.evader_position(D_E)) - ref.evader_position(D_E))) > 1e-5  # it moved


def test_crb_matches_monte_carlo_of_the_constrained_estimator() -> None:
    rng = np.random.default_rng(14)
    X = random_pattern(rng, n=10, size=0.6)
    p = Pose.from_center(2.0, 2.5, math.atan2(2.0, D_E - 2.5))
    sigma = 2e-4
    clean = views(X, p, omni=True)
    est = TrifocalEstimator(D_E, D_I)
    errs = []
    for _ in range(300):
        u, v, w = (
            points_from_bearings(bearings_from_points(a) + sigma * rng.standard_normal(10)) for a in clean
        )
        est.initialize(u, v)
        errs.append(est.estimate(w).position - truth(p))
    cov = np.cov(np.array(errs).T)
    crb = position_crb(X, p, D_I, D_E, sigma)
    assert np.trace(cov) == pytest.approx(np.trace(crb), rel=0.25)
