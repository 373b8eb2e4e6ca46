"""The measurement of docs/occlusion.md: how often one target shows enough markers, and the chosen default.

``python -m pytest tests/cameras/test_occlusion_measurement.py -m slow -s`` prints every table of the doc
(and checks that the doc holds them verbatim).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pytest

from pursuit_env.cameras import (
    RECOMMENDED_TARGETS,
    BodySurface,
    ConvexPrism,
    MarkerPattern,
    OmnidirectionalCamera,
    PinholeCamera,
    observe,
    visibility_statistics,
)
from pursuit_env.cameras.body import default_visibility_patterns, heading_rotations, visibility_table

DOC = Path(__file__).resolve().parents[2] / "docs" / "occlusion.md"
PINHOLE = {"conventional": PinholeCamera.default()}
BANDS = {"1.5-5 m": (1.5, 5.0), "1.0-1.5 m": (1.0, 1.5)}


# --- other arrangements of the copies, for the comparison in the doc ----------------------------------------


@dataclass(frozen=True)
class Arrangement:
    """Markers and solids in the body frame, with what `visibility_statistics` reads of a pattern."""

    targets: int
    scale: float
    body_points: np.ndarray
    solids: tuple[ConvexPrism, ...]

    @cached_property
    def surface(self) -> BodySurface:
        return BodySurface(self.body_points, self.solids)

    @property
    def target_of(self) -> np.ndarray:
        return np.repeat(np.arange(self.targets), 9)

    @property
    def body_radius(self) -> float:
        return float(max(np.max(np.linalg.norm(s.vertices, axis=1)) for s in self.solids))


def apex_outward(k: int, hub: bool, scale: float = 0.9) -> Arrangement:
    """Copy j = the target turned by a_j (apex outward), its back face (markers 3-6) on a hub, the prism over
    the convex hull of the back edges: a 2k-gon of alternate sides `scale` and `scale / 3` (the same gap
    rule), so rho^2 = (A^2 + B^2 + 2 A B cos(pi/k)) / sin(pi/k)^2, A = scale / 2, B = scale / 6. With
    ``hub=False`` the same copies without the hub (lines of sight pass between them)."""
    one = MarkerPattern(scale=scale)
    A, B = scale / 2.0, scale / 6.0
    rho2 = (A * A + B * B + 2 * A * B * math.cos(math.pi / k)) / math.sin(math.pi / k) ** 2
    mount = math.sqrt(rho2 - A * A) + scale / (2.0 * math.sqrt(3.0))  # back face at the hub's inradius
    z0, z1 = one.body_solids_local[0].z_min, one.body_solids_local[0].z_max
    pts, solids = [], []
    for j in range(k):
        a = 2 * math.pi * j / k
        c, s = math.cos(a), math.sin(a)
        q = one.body_points.copy()
        q[:, :2] = one.body_points[:, :2] @ np.array([[c, s], [-s, c]]) + mount * np.array([-s, c])
        pts.append(q)
        solids.append(ConvexPrism(q[[0, 6, 3], :2], z0, z1))
    P = np.vstack(pts)
    if hub:
        back = P[np.concatenate([9 * j + np.array([3, 6]) for j in range(k)]), :2]
        solids.append(ConvexPrism(back[np.argsort(np.arctan2(back[:, 1], back[:, 0]))], z0, z1))
    return Arrangement(k, scale, P, tuple(solids))


def face_outward(k: int, hub: bool) -> Arrangement:
    """`MarkerPattern.ring(k)`, with or without its hub."""
    p = MarkerPattern.ring(k)
    return Arrangement(k, p.scale, p.body_points, p.body_solids_local if hub else p.body_solids_local[:k])


def arrangements() -> dict[str, Arrangement]:
    out: dict[str, Arrangement] = {}
    for k in (2, 3, 4):
        out[f"{k} copies, face outward, hub (ring({k}))"] = face_outward(k, True)
        out[f"{k} copies, face outward, no hub"] = face_outward(k, False)
        out[f"{k} copies, apex outward, back faces on a hub"] = apex_outward(k, True)
        out[f"{k} copies, apex outward, no hub"] = apex_outward(k, False)
    return out


# --- the doc's tables ----------------------------------------------------------------------------------------


def main_rows(distance: tuple[float, float]) -> list[dict]:
    return visibility_statistics(n_poses=20000, distance=distance, seed=0)


def doc_tables() -> dict[str, str]:
    tables = {f"patterns, {band}": visibility_table(main_rows(d)) for band, d in BANDS.items()}
    tables["arrangements, 1.5-5 m"] = visibility_table(visibility_statistics(arrangements(), PINHOLE, n_poses=20000))
    return tables


def recommend(rows_by_band: dict[str, list[dict]]) -> str:
    """The doc's criterion: among the patterns whose best target shows >= 4 markers in every pose of every
    band with both cameras (P = 1.000 to 3 decimals: the structured estimator can always run), the one with
    the highest P(>= 7 of one target) at 1.5-5 m (the paper's SVD), the conventional camera's."""
    names = [r["pattern"] for r in rows_by_band["1.5-5 m"] if r["camera"] == "conventional"]
    ok = [
        n
        for n in names
        if all(round(r["p_best_ge_4"], 3) == 1.0 for rows in rows_by_band.values() for r in rows if r["pattern"] == n)
    ]
    p7 = {r["pattern"]: r["p_best_ge_7"] for r in rows_by_band["1.5-5 m"] if r["camera"] == "conventional"}
    return max(ok, key=lambda n: p7[n])


# --- fast checks of the statistic itself ----------------------------------------------------------------------


@pytest.mark.parametrize("cam", [PinholeCamera.default(), OmnidirectionalCamera()], ids=["pinhole", "omni"])
def test_single_target_statistics_match_the_triangle(cam):
    """One triangular prism seen from d: two faces (7 markers) for a fraction acos(r/d)/60deg - 1 of body
    headings, else one face (4 markers); averaged over d uniform in [1.5, 5] m."""
    n = 6000
    (row,) = visibility_statistics({"one": MarkerPattern()}, {"cam": cam}, n_poses=n, seed=3)
    r = MarkerPattern().scale / (2.0 * math.sqrt(3.0))
    d = np.linspace(1.5, 5.0, 100001)
    expect = float(np.mean(np.degrees(np.arccos(r / d)) / 60.0 - 1.0))
    assert abs(row["p_best_ge_7"] - expect) < 4.0 * row["p_best_ge_7_se"] + 1e-3
    assert row["p_best_ge_4"] == 1.0
    hist = np.array(row["histogram"])
    assert hist.sum() == n and hist[4] + hist[7] == n  # never another count
    assert row["mean_best"] == pytest.approx(4.0 + 3.0 * row["p_best_ge_7"])
    assert row["p_ge_4_spread"] == row["p_best_ge_7"]  # 4 visible = one face = a line in the top view


@pytest.mark.parametrize("cam", [PinholeCamera.default(), OmnidirectionalCamera()], ids=["pinhole", "omni"])
def test_statistics_match_a_loop_over_poses(cam):
    """The vectorized statistic equals visible_markers + observe pose by pose (the documented draws)."""
    pat = MarkerPattern.ring(3)
    n = 300
    (row,) = visibility_statistics({"p": pat}, {"c": cam}, n_poses=n, seed=7, chunk=64)
    rng = np.random.default_rng(7)
    d, psi = rng.uniform(1.5, 5.0, n), rng.uniform(-np.pi, np.pi, n)
    pose = np.zeros(3)
    best = []
    for di, pi in zip(d, psi, strict=True):
        ev = np.array([cam.mount_offset + di, 0.0])
        seen = pat.visible_markers(cam, pose, ev, pi) & observe(cam, pat.world_points(*ev, pi), pose).visible
        best.append(np.bincount(pat.target_of[seen], minlength=3).max())
    assert row["histogram"] == np.bincount(best, minlength=10).tolist()
    M = heading_rotations(np.array([0.3, -2.0]))
    for i, a in enumerate((0.3, -2.0)):
        np.testing.assert_array_equal(M[i], pat.world_transform(0.0, 0.0, a)[0])


def test_statistics_are_deterministic_and_check_arguments():
    pats = {"p": MarkerPattern.ring(2)}
    a = visibility_statistics(pats, PINHOLE, n_poses=500, seed=1)
    assert a == visibility_statistics(pats, PINHOLE, n_poses=500, seed=1, chunk=77)
    assert a != visibility_statistics(pats, PINHOLE, n_poses=500, seed=2)
    for kwargs, match in (
        ({"n_poses": 0}, "n_poses"),
        ({"distance": (2.0, 1.0)}, "distance"),
        ({"distance": (0.0, 1.0)}, "distance"),
        ({"chunk": 0}, "chunk"),
    ):
        with pytest.raises(ValueError, match=match):
            visibility_statistics(pats, PINHOLE, **kwargs)


def test_arrangements_are_valid_bodies():
    for name, arr in arrangements().items():
        assert arr.surface.n_points == 9 * arr.targets, name  # markers on the surface, inside no solid


# --- the doc -------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_doc_tables_are_current():
    text = DOC.read_text()
    for name, table in doc_tables().items():
        print(f"\n{name}\n{table}")
        assert table in text, f"docs/occlusion.md lacks the current table '{name}' (printed above)"


@pytest.mark.slow
def test_recommendation_follows_from_the_measurement():
    rows = {band: main_rows(d) for band, d in BANDS.items()}
    chosen = recommend(rows)
    pats = default_visibility_patterns()
    assert pats[chosen] == MarkerPattern.recommended_ring()
    assert pats[chosen].targets == RECOMMENDED_TARGETS


@pytest.mark.slow
def test_facing_outward_on_a_hub_beats_apexes_outward_on_a_hub():
    rows = {r["pattern"]: r for r in visibility_statistics(arrangements(), PINHOLE, n_poses=20000)}
    single = visibility_statistics({"one": MarkerPattern()}, PINHOLE, n_poses=20000)[0]["p_best_ge_7"]
    for k in (2, 3, 4):
        chosen = rows[f"{k} copies, face outward, hub (ring({k}))"]["p_best_ge_7"]
        glued = rows[f"{k} copies, apex outward, back faces on a hub"]["p_best_ge_7"]
        assert chosen > glued + 0.1 and glued < single  # glued apexes-outward copies do worse than one target
