"""The paper's pipeline measured on its own terms: why Algorithm 1 as printed fails on rendered images.

Three parts, all with the project's cameras and the 0.9 m marker prism (docs/paper_pipeline.md):

1. **Noise amplification** on exact projections (no rendering): the evader at random states in view (r 1.5-5 m),
   both auxiliary views exact, Gaussian pixel noise on the current view only. Median / p95 range error of the
   paper's SVD tensor on the raw 1D points (Eq. 24 as printed), the same with Hartley-style normalization, and
   the structured (Eq. 26) estimator, against the Cramer-Rao bound of the range given the pattern (the Fisher
   information of the markers' bearings over the evader's position and body heading).
2. **Where it grows**: the same at 0.1 px by range and by the pattern's size, with the singular values of Eq.
   24's design matrix (exact data: the smallest, sigma_8, is the tensor's null direction, ~0; the noise is
   amplified by 1 / sigma_7, the next one).
3. **In play**: ``VisualPursuer(preset="paper")`` (`PAPER_PIPELINE`) against the optimal and the unpredictable
   evader from the Sec. 6.2 (conventional camera) and 6.3 (omnidirectional) starts, under the "paper" sensing
   (exact point projections, one frame per auxiliary view) with no noise, with pixel noise added to the
   projections, with smaller patterns, and on rendered noise-free images (the "ideal" sensing, one frame per
   auxiliary view); the state law's capture time in the same game beside each.

Usage: ``pursuit-env study paper-pipeline [--states 150] [--seed 0] [--workers 2] [--no-write]``
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pursuit_env.experiments.arguments import command_parser, positive_int

OUTPUT = Path("docs") / "paper_pipeline.md"
"""Where the study writes its tables (relative to the working directory: run it from the checkout)."""

CAMERAS = ("conventional", "omnidirectional")
PIPELINES: dict[str, dict[str, object]] = {
    "paper's SVD (raw points)": {"estimator": "svd", "normalize": False},
    "SVD + normalization": {"estimator": "svd", "normalize": True},
    "structured (Eq. 26)": {"estimator": "constrained-linear"},
}
"""The per-frame estimators compared in parts 1 and 2 (filter off: one frame, one estimate)."""
NOISE_PX = (0.0, 0.01, 0.05, 0.1, 0.5)
PATTERN_SCALES = (0.45, 0.9, 1.8)
RANGE_BINS = ((1.5, 2.5), (2.5, 3.5), (3.5, 5.0))
PLAY_NOISE_PX = (0.005, 0.01, 0.02, 0.05, 0.1)
PLAY_SCALES = (0.6, 0.45, 0.3)
PLAY_SCALE_NOISE_PX = 0.01
"""Pixel noise of the pattern-size sweep in play (with none, any pattern is exact)."""
WITHIN = 0.05
"""'Captures within 5 % of the state law': capture time <= 1.05 x the feedback law's in the same game."""
START = {"conventional": (1.07, 1.97), "omnidirectional": (1.5, 0.75)}
"""The paper's Sec. 6.2 and 6.3 starts."""
MEDIAN_ABS = 0.6744897501960817
"""Median of |N(0, 1)|: an efficient estimator's median absolute error is this times the bound's std."""
PURSUER_POSE = np.array([0.0, 0.0, math.pi / 2])
"""The pursuer at the origin facing +y: world coordinates are the reduced frame's."""


# --- parts 1 and 2: one frame's estimate from exact projections ------------------------------------------


def _pursuer(camera: str, scale: float, pipeline: dict[str, object]):  # noqa: ANN202 - a VisualPursuer
    from policies.visual import VisualPursuer
    from pursuit_env.cameras import MarkerPattern
    from pursuit_env.params import GameParams
    from pursuit_env.sensing import PAPER
    from pursuit_env.sensing.perception import Perception

    pattern = MarkerPattern(scale=scale)
    vp = VisualPursuer(camera, pattern=pattern, filter=None, aux_frames=1, noise=None, **pipeline)
    vp.reset(GameParams(), np.random.default_rng(0), 0.01)
    perception = Perception(vp.camera, pattern, PAPER)
    vp.receive_initialization(perception.initialization_views(None))  # both auxiliary views exact
    return vp, perception


def random_states(camera: str, scale: float, n: int, seed: int) -> list[tuple[float, float, float]]:
    """``n`` evader states (x, y, body heading) at r 1.5-5 m with every marker in the camera's image."""
    _, perception = _pursuer(camera, scale, PIPELINES["structured (Eq. 26)"])
    rng = np.random.default_rng(seed)
    half = perception.camera.half_fov if camera == "conventional" else math.pi
    out: list[tuple[float, float, float]] = []
    while len(out) < n:
        r, phi, psi = rng.uniform(1.5, 5.0), rng.uniform(-half, half), rng.uniform(-math.pi, math.pi)
        x, y = r * math.sin(phi), r * math.cos(phi)
        if np.all(np.isfinite(perception.features(PURSUER_POSE, np.array([x, y]), psi))):
            out.append((x, y, psi))
    return out


def range_crb(camera: str, perception, state: tuple[float, float, float], sigma_px: float) -> float:  # noqa: ANN001
    """Cramer-Rao bound (std, m) of the range from the markers' bearings with ``sigma_px`` pixel noise, given
    the pattern: the Fisher information over (x, y, body heading) by central differences."""
    cam = perception.camera

    def bearings(theta: np.ndarray) -> np.ndarray:
        return cam.pixel_to_bearing(perception.features(PURSUER_POSE, theta[:2], float(theta[2])))

    theta = np.array(state, dtype=float)
    px = perception.features(PURSUER_POSE, theta[:2], float(theta[2]))
    if camera == "conventional":
        t = cam.pixel_to_bearing(px)
        sigma_t = sigma_px * np.cos(t) ** 2 / cam.fx
    else:
        sigma_t = sigma_px / np.hypot(px[:, 0] - cam.u0, px[:, 1] - cam.v0)
    h = 1e-6
    jac = np.column_stack(
        [(bearings(theta + h * e) - bearings(theta - h * e)) / (2.0 * h) for e in np.eye(3)]
    )  # (N, 3)
    fisher = (jac / sigma_t[:, None] ** 2).T @ jac
    r = math.hypot(theta[0], theta[1])
    g = np.array([theta[0] / r, theta[1] / r, 0.0])
    return float(math.sqrt(g @ np.linalg.solve(fisher, g)))


def frame_errors(
    camera: str, scale: float, pipeline: dict[str, object], states: list, sigma_px: float, seed: int
) -> np.ndarray:
    """Relative range error of one frame's estimate at each state (NaN where the estimate was refused)."""
    from policies.visual import STATUS_OK

    vp, perception = _pursuer(camera, scale, pipeline)
    rng = np.random.default_rng(seed)
    out = np.full(len(states), np.nan)
    for k, (x, y, psi) in enumerate(states):
        px = perception.features(PURSUER_POSE, np.array([x, y]), psi)
        px = px + sigma_px * rng.standard_normal(px.shape)  # the same draws for every pipeline
        status, raw, *_ = vp._measure(None, px)
        if status == STATUS_OK:
            out[k] = abs(math.hypot(*raw) - math.hypot(x, y)) / math.hypot(x, y)
    return out


def singular_values(camera: str, scale: float, states: list, normalize: bool) -> np.ndarray:
    """Singular values (states, 8) of Eq. 24's design matrix on exact data, over sigma_1 (raw or normalized)."""
    from pursuit_env.vision.trifocal.svd import design_matrix, normalizing_transform

    vp, perception = _pursuer(camera, scale, PIPELINES["paper's SVD (raw points)"])
    u, v = vp.aux_points
    out = []
    for x, y, psi in states:
        w = vp.points_1d(perception.features(PURSUER_POSE, np.array([x, y]), psi))
        ok = np.all(np.isfinite(np.hstack([u, v, w])), axis=1)  # markers seen in all three views
        a, b, c = u[ok], v[ok], w[ok]
        if normalize:
            a, b, c = (p @ normalizing_transform(p).T for p in (a, b, c))
            a, b, c = (p / np.linalg.norm(p, axis=1, keepdims=True) for p in (a, b, c))
        s = np.linalg.svd(design_matrix(a, b, c), compute_uv=False)
        out.append(s / s[0])
    return np.array(out)


def _stats(err: np.ndarray) -> str:
    ok = np.isfinite(err)
    if not ok.any():
        return "refused"
    med, p95 = np.median(err[ok]) * 100, np.percentile(err[ok], 95) * 100
    refused = f", {np.count_nonzero(~ok)} refused" if not ok.all() else ""
    return f"{med:.2f} % / {p95:.2f} %{refused}"


def accuracy_tables(n: int, seed: int) -> list[str]:
    lines = [
        "## 1. Noise amplification (exact projections, one frame)",
        "",
        f"{n} random states per camera (seed {seed}, r 1.5-5 m, every marker in the image, any body heading), "
        "the 0.9 m prism, both auxiliary views exact, Gaussian noise on the current view's marker centres; "
        "median / p95 relative range error of one frame's estimate (\"refused\": Algorithm 1's transfer-error "
        "test rejected the tensor). Cramer-Rao: the median |range error| of an efficient unbiased estimator "
        "that knows the pattern (0.674 x the bound's std, per state, relative to the range; median over the "
        "states), to compare with the medians beside it.",
        "",
    ]
    for camera in CAMERAS:
        states = random_states(camera, 0.9, n, seed)
        _, perception = _pursuer(camera, 0.9, PIPELINES["structured (Eq. 26)"])
        lines += [f"**{camera} camera**", "", "| pixel noise | " + " | ".join(PIPELINES) + " | Cramer-Rao bound |"]
        lines.append("|---" * (len(PIPELINES) + 2) + "|")
        for sigma in NOISE_PX:
            cells = [_stats(frame_errors(camera, 0.9, p, states, sigma, seed + 1)) for p in PIPELINES.values()]
            crb = (
                np.median([MEDIAN_ABS * range_crb(camera, perception, s, sigma) / math.hypot(*s[:2]) for s in states])
                * 100
                if sigma > 0
                else 0.0
            )
            lines.append(f"| {sigma:g} px | " + " | ".join(cells) + f" | {crb:.2f} % |")
        lines.append("")
    return lines


def growth_tables(n: int, seed: int) -> list[str]:
    sigma = 0.1
    lines = [
        "## 2. Where the amplification comes from (0.1 px, conventional camera)",
        "",
        "Median relative range error by range bin and by the pattern's size (its width across; Cramer-Rao as in "
        "part 1), and the "
        "median of Eq. 24's singular values over the largest, on exact data: sigma_8 is the tensor's null "
        "direction (~0), sigma_7 the one that sets the noise gain (a small sigma_7 means a nearly 2-D null "
        "space, the degenerate configuration Algorithm 1 tests for). The auxiliary views drop markers whose "
        "discs overlap (and those out of view): with 7 markers, the minimal case, Eq. 24 has an exact null "
        "vector and normalization cannot change the solution.",
        "",
        "| pattern (markers in both auxiliary views) | range | paper's SVD (raw) | SVD + normalization | structured "
        "| Cramer-Rao | sigma_7 / sigma_1 raw | sigma_7 / sigma_1 normalized |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    camera = "conventional"
    for scale in PATTERN_SCALES:
        states = random_states(camera, scale, n, seed)
        vp, perception = _pursuer(camera, scale, PIPELINES["structured (Eq. 26)"])
        n_aux = int(np.count_nonzero(np.all(np.isfinite(np.hstack(vp.aux_points)), axis=1)))
        r = np.array([math.hypot(s[0], s[1]) for s in states])
        errs = [frame_errors(camera, scale, p, states, sigma, seed + 1) for p in PIPELINES.values()]
        crb = MEDIAN_ABS * np.array([range_crb(camera, perception, s, sigma) for s in states]) / r
        sv_raw = singular_values(camera, scale, states, normalize=False)[:, 6]
        sv_norm = singular_values(camera, scale, states, normalize=True)[:, 6]
        for lo, hi in RANGE_BINS:
            m = (r >= lo) & (r < hi)
            if not m.any():
                continue
            cells = []
            for e in errs:
                ok = m & np.isfinite(e)
                cells.append(f"{np.median(e[ok]) * 100:.2f} %" if ok.any() else "refused")
            lines.append(
                f"| {scale:g} m ({n_aux}) | {lo:g}-{hi:g} m | " + " | ".join(cells)
                + f" | {np.median(crb[m]) * 100:.2f} % | {np.median(sv_raw[m]):.2e} | {np.median(sv_norm[m]):.2e} |"
            )
    lines.append("")
    return lines


# --- part 3: in play ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Game:
    camera: str
    evader: str
    sensing: str
    noise_px: float
    scale: float
    seed: int


def play(game: Game) -> tuple[Game, bool, float, float]:
    """(game, captured, the paper pipeline's capture time, the feedback law's in the same game)."""
    from policies.pursuers import FeedbackPursuer
    from policies.registry import make_evader
    from policies.visual import VisualPursuer
    from pursuit_env.cameras import ImageNoise, MarkerPattern
    from pursuit_env.envs.simulate import simulate

    start = START[game.camera]
    pattern = MarkerPattern(scale=game.scale)
    noise = ImageNoise(game.noise_px) if game.noise_px > 0 else None
    law = simulate(FeedbackPursuer(), make_evader(game.evader), start, seed=game.seed, max_time=12.0)
    ep = simulate(
        VisualPursuer(game.camera, preset="paper"),
        make_evader(game.evader),
        start,
        seed=game.seed,
        sensing=game.sensing,
        noise=noise,
        pattern=pattern,
        max_time=12.0,
    )
    return game, bool(ep.captured), float(ep.capture_time), float(law.capture_time)


def play_games(seed: int) -> list[Game]:
    out = []
    for camera in CAMERAS:
        for evader in ("optimal", "unpredictable"):
            out.append(Game(camera, evader, "paper", 0.0, 0.9, seed))
            out += [Game(camera, evader, "paper", s, 0.9, seed) for s in PLAY_NOISE_PX]
            out += [Game(camera, evader, "paper", PLAY_SCALE_NOISE_PX, s, seed) for s in PLAY_SCALES]
            out.append(Game(camera, evader, "ideal", 0.0, 0.9, seed))
    return out


def _cell(captured: bool, t: float, law: float) -> str:
    if not captured:
        return "not captured in 12 s"
    mark = "" if t <= (1.0 + WITHIN) * law else " (> 5 %)"
    return f"{t:.2f} s, {100 * (t / law - 1):+.1f} %{mark}"


def play_tables(seed: int, workers: int) -> list[str]:
    games = play_games(seed)
    with ProcessPoolExecutor(workers) as pool:
        rows = list(pool.map(play, games, chunksize=1))
    lines = [
        "## 3. In play: `VisualPursuer(preset=\"paper\")`",
        "",
        "Algorithm 1 as printed (`PAPER_PIPELINE`: the SVD tensor on raw points, one frame per auxiliary view, "
        "no filter, no boundary layer) from the Sec. 6.2 start (1.07, 1.97) with the conventional camera and "
        f"the Sec. 6.3 start (1.5, 0.75) with the omnidirectional one, seed {seed}; capture time and its excess "
        "over the feedback law's in the same game (marked when over 5 %).",
        "",
        "| world | conventional vs optimal | conventional vs unpredictable | omnidirectional vs optimal | "
        "omnidirectional vs unpredictable |",
        "|---|---|---|---|---|",
    ]
    keys = sorted(
        {(g.sensing, g.noise_px, g.scale) for g, *_ in rows}, key=lambda k: (k[0] != "paper", k[2] < 0.9, k[1], -k[2])
    )
    for sensing, noise, scale in keys:
        if sensing == "paper":
            name = f"\"paper\" sensing (exact projections), {scale:g} m pattern, {noise:g} px on the points"
        else:
            name = "\"ideal\" sensing: rendered noise-free images, one per auxiliary view"
        cells = []
        for camera in CAMERAS:
            for evader in ("optimal", "unpredictable"):
                (row,) = [r for r in rows if r[0] == Game(camera, evader, sensing, noise, scale, seed)]
                cells.append(_cell(*row[1:]))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("")
    # the largest noise and the smallest pattern within 5 %, per camera and evader
    lines += ["Within 5 % of the state law (of the values tried):", ""]
    for camera in CAMERAS:
        for evader in ("optimal", "unpredictable"):
            ok_noise = [
                g.noise_px
                for g, cap, t, law in rows
                if g.camera == camera and g.evader == evader and g.sensing == "paper" and g.scale == 0.9
                and cap and t <= (1.0 + WITHIN) * law
            ]
            ok_scale = [
                g.scale
                for g, cap, t, law in rows
                if g.camera == camera and g.evader == evader and g.sensing == "paper"
                and g.noise_px == PLAY_SCALE_NOISE_PX and cap and t <= (1.0 + WITHIN) * law
            ]
            lines.append(
                f"- {camera} vs {evader}: largest pixel noise {max(ok_noise):g} px"
                if ok_noise
                else f"- {camera} vs {evader}: no noise level tried"
            )
            lines[-1] += (
                f"; smallest pattern {min(ok_scale):g} m at {PLAY_SCALE_NOISE_PX:g} px" if ok_scale else
                f"; no pattern tried at {PLAY_SCALE_NOISE_PX:g} px"
            )
    lines.append("")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = command_parser("pursuit-env study paper-pipeline", __doc__)
    ap.add_argument("--states", type=positive_int, default=150, help="random states per table (parts 1, 2)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the states, the noise and the games")
    ap.add_argument("--workers", type=positive_int, default=2, help="processes for the games of part 3")
    ap.add_argument("--no-write", action="store_true", help=f"print only, do not write {OUTPUT}")
    args = ap.parse_args(argv)
    lines = [
        "# The paper's pipeline, measured (`pursuit-env study paper-pipeline`)",
        "",
        "Algorithm 1 as printed is exact on exact projections and amplifies pixel noise far more than the "
        "structured estimator; rendered \"noise-free\" images are not exact (the discs' centroids are quantized "
        "to ~0.1 px), which is enough to defeat it. Generated by the command above; see also docs/visual.md.",
        "",
    ]
    for part in (accuracy_tables(args.states, args.seed), growth_tables(args.states, args.seed)):
        lines += part
        print("\n".join(part), flush=True)
    part = play_tables(args.seed, args.workers)
    lines += part
    print("\n".join(part), flush=True)
    if not args.no_write:
        OUTPUT.parent.mkdir(parents=True, exist_ok=True)
        OUTPUT.write_text("\n".join(lines).rstrip() + "\n")
        print(f"wrote {OUTPUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
