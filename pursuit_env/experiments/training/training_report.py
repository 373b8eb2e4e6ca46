"""Train the adversarial evaders and the learned pursuers, evaluate them and write docs/training.md.

One command (``pursuit-env training-report``) trains, on 2 worker processes:
evaders (PPO) against the open-loop, pure-pursuit and feedback pursuers, a pursuer (PPO) against the
RandomEvader and one against the feedback-trained evader; then plays every model and the scripted
baselines on held-out starts with `simulate` at the paper's dt, and writes the tables (true capture
times against `game_value`; regret = capture time - value). ``--quick`` is a smoke-test budget.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib.util
import json
import math
import multiprocessing as mp
import os
import resource
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pursuit_env.experiments.arguments import command_parser, positive_float, positive_int
from pursuit_env.params import GameParams

OUT_DIR = Path("runs/training_report")
DOC = Path("docs/training.md")


PURSUERS = ["open-loop", "pure-pursuit", "feedback"]
PURSUER_EVADERS = {
    "random": "random",
    "unpredictable": "unpredictable",
    "optimal": "optimal",
    "trained (vs feedback)": "",
}
LEARNED = ["pursuer-random", "pursuer-evader"]


def _budget(quick: bool) -> dict[str, int]:
    scale = 0.05 if quick else 1.0
    return {
        name: max(2048, int(steps * scale))
        for name, steps in {
            "evader-open-loop": 100_000,
            "evader-pure-pursuit": 100_000,
            "evader-feedback": 150_000,
            "pursuer-random": 200_000,
            "pursuer-evader": 50_000,
        }.items()
    }


def _train_job(kw: dict[str, Any]) -> dict[str, Any]:
    """Worker: one training run (TrainConfig kwargs); returns its metadata."""
    from pursuit_env.experiments.training.config import TrainConfig
    from pursuit_env.experiments.training.trainer import train

    result = train(TrainConfig(**kw))
    return result.metadata


def _eval_job(pursuer: str, evader: str, starts: list, dt: float, max_time: float, seed: int) -> list[dict]:
    """Worker: play (pursuer, evader) registry specs from every start (one instance each, reset per episode)."""
    import torch

    from pursuit_env.experiments.training.evaluation import evaluate
    from pursuit_env.experiments.training.opponents import build_evader, build_pursuer

    torch.set_num_threads(1)
    try:
        p, e = build_pursuer(pursuer), build_evader(evader)
    except (ValueError, ImportError) as err:  # e.g. a visual pursuer that is not finished yet
        return [{"error": str(err)}]
    return evaluate(lambda: (p, e), np.asarray(starts), GameParams(), dt, max_time, seed)


def _fmt(v: float, digits: int = 3, sign: bool = False) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:+.{digits}f}" if sign else f"{v:.{digits}f}"


def _row_summary(results: list[dict], max_time: float) -> dict[str, Any]:
    from pursuit_env.experiments.training.evaluation import summarize

    s = summarize(results, max_time)
    caps = [r["capture_time"] for r in results if r["captured"]]
    s["mean_capture_time"] = float(np.mean(caps)) if caps else math.nan
    return s


def main(argv: Sequence[str] | None = None) -> int:
    parser = command_parser("pursuit-env training-report", __doc__)
    parser.add_argument("--quick", action="store_true", help="5%% of the training budget (a smoke test)")
    parser.add_argument("--workers", type=positive_int, default=2, help="training processes")
    parser.add_argument("--eval-starts", type=positive_int, default=16, help="held-out evaluation starts per pair")
    parser.add_argument("--eval-dt", type=positive_float, default=0.01, help="time step of the evaluation games (s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the training runs")
    parser.add_argument("--out", default=str(OUT_DIR), help="folder of the models and results.json")
    parser.add_argument("--doc", default=str(DOC), help="the Markdown report it writes")
    parser.add_argument("--eval-only", action="store_true", help="reuse the models already in OUT")
    parser.add_argument("--render-only", action="store_true", help="rewrite the doc from OUT/results.json")
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.render_only:
        data = json.loads((Path(args.out) / "results.json").read_text())
        Path(args.doc).write_text(render(data, PURSUERS, list(PURSUER_EVADERS), LEARNED, args))
        return 0
    t0 = time.perf_counter()
    out = Path(args.out)
    budget = _budget(args.quick)
    dt_train, max_time = 0.05, 20.0
    common = dict(
        seed=args.seed,
        dt=dt_train,
        max_time=max_time,
        n_eval_starts=8,
        vec_env="dummy",
        progress=False,
        torch_threads=1,
    )
    jobs = {
        "evader-open-loop": dict(role="evader", opponent="open-loop", start_pool=32, n_envs=8),
        "evader-pure-pursuit": dict(role="evader", opponent="pure-pursuit", n_envs=8),
        "evader-feedback": dict(role="evader", opponent="feedback", n_envs=16, vec_env="native"),
        "pursuer-random": dict(role="pursuer", opponent="random", n_envs=16, vec_env="native", shaping=1.0),
    }
    for name, kw in jobs.items():
        kw.update({k: v for k, v in common.items() if k not in kw})
        kw["total_timesteps"] = budget[name]
        kw["out"] = str(out / name)
        kw["eval_freq"] = budget[name] // 4
    meta: dict[str, dict] = {}
    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(args.workers, mp_context=ctx) as pool:
        futures = {} if args.eval_only else {pool.submit(_train_job, kw): name for name, kw in jobs.items()}
        if args.eval_only:
            for name in [*jobs, "pursuer-evader"]:
                meta[name] = json.loads((out / name / "model.json").read_text())
        while futures:
            done, _ = cf.wait(futures, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                name = futures.pop(fut)
                meta[name] = fut.result()
                print(f"[{time.perf_counter() - t0:7.1f} s] trained {name}", file=sys.stderr, flush=True)
                if name == "evader-feedback":
                    kw = dict(common, role="pursuer", opponent=f"model:{out / name}", n_envs=8, shaping=1.0)
                    kw.update(total_timesteps=budget["pursuer-evader"], out=str(out / "pursuer-evader"))
                    kw["eval_freq"] = budget["pursuer-evader"] // 4
                    futures[pool.submit(_train_job, kw)] = "pursuer-evader"
        train_done = time.perf_counter() - t0

        # --- evaluation on held-out starts at the paper's dt ---------------------------------------------
        from pursuit_env.experiments.training.starts import sample_starts

        params = GameParams()
        starts = sample_starts(args.eval_starts, params, 5.0, np.random.default_rng(2024)).tolist()
        visual_ok = importlib.util.find_spec("policies.visual") is not None
        pursuers = PURSUERS
        evader_model = {p: f"model:{out / ('evader-' + p)}" for p in pursuers}
        pairs: dict[tuple[str, str], Any] = {}
        for p in pursuers:
            for e in ("trained", "random", "optimal"):
                spec = evader_model[p] if e == "trained" else e
                pairs[(p, e)] = (p, spec, starts)
        if visual_ok:
            # The forward camera starts with the evader in view (Theorem 2's premise), as in the league.
            from pursuit_env.experiments.league import start_cone

            cone = start_cone("visual-conventional")
            in_view = [s for s in starts if abs(np.arctan2(s[0], s[1])) <= cone][:6]
            for p in ("visual-conventional",):
                for e in ("trained", "random"):
                    spec = evader_model["feedback"] if e == "trained" else e
                    pairs[(p, e)] = (p, spec, in_view)
        learned = {name: f"model:{out / name}" for name in LEARNED}
        pursuer_evaders = {**PURSUER_EVADERS, "trained (vs feedback)": evader_model["feedback"]}
        for ename, espec in pursuer_evaders.items():
            for pname, pspec in [("feedback", "feedback"), *learned.items()]:
                pairs[(f"P:{pname}", ename)] = (pspec, espec, starts[:8])
        efut = {
            pool.submit(_eval_job, ps, es, st, args.eval_dt, max_time, 7): key for key, (ps, es, st) in pairs.items()
        }
        evals = {efut[f]: f.result() for f in cf.as_completed(efut)}
    broken = [k for k, v in evals.items() if v and "error" in v[0]]
    visual_ok = visual_ok and not any(k[0].startswith("visual") for k in broken)
    evals = {k: v for k, v in evals.items() if k not in broken}
    for k in broken:
        print(f"skipped {k}: {evals_error(k, efut)}", file=sys.stderr)
    wall = time.perf_counter() - t0
    cpu = _cpu_seconds()
    data = {
        "meta": meta,
        "evals": {f"{k[0]}|{k[1]}": v for k, v in evals.items()},
        "wall_s": wall,
        "train_wall_s": train_done,
        "cpu_s": cpu,
        "budget": budget,
        "eval_dt": args.eval_dt,
        "visual_available": visual_ok,
        "quick": args.quick,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(data, indent=1, default=float))
    text = render(data, pursuers, list(pursuer_evaders), list(learned), args)
    Path(args.doc).parent.mkdir(parents=True, exist_ok=True)
    Path(args.doc).write_text(text)
    print(text)
    return 0


def evals_error(key: tuple, efut: dict) -> str:
    for f, k in efut.items():
        if k == key:
            return f.result()[0]["error"]
    return "?"


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def render(data: dict[str, Any], pursuers: list[str], evaders: list[str], learned: list[str], args: Any) -> str:
    """docs/training.md from the results."""
    ev, meta, dt = data["evals"], data["meta"], data["eval_dt"]
    max_time = 20.0
    tol = 2 * dt
    lines = [
        "# Trained evaders and learned pursuers (stable-baselines3)",
        "",
        "Produced by `pursuit-env training-report"
        + (" --quick" if data["quick"] else "")
        + f"`: wall time {data['wall_s'] / 60:.1f} min (training {data['train_wall_s'] / 60:.1f} min), "
        f"CPU time {data['cpu_s'] / 60:.1f} min over {args.workers} worker processes "
        f"({os.cpu_count()} cores; other jobs on the machine inflate the wall time). Models, checkpoints and "
        "raw results (`results.json`) are in `runs/training_report/`.",
        "",
        f"Setup: default GameParams (Vp = 1, Ve = 0.5, b = l = 1); PPO (MLP 64x64, gamma 0.99), training dt = "
        f"0.05 s, max_time = {max_time:g} s, starts uniform in area over 1.05 l <= r <= 5 m (the open-loop "
        "evader trains on a pool of 32 such starts, because each open-loop plan costs ~1 s of optimal-evader "
        "searches). Training steps: "
        + ", ".join(f"{k} {v}" for k, v in data["budget"].items())
        + ". The training reward is the survival time plus the potential-based distance shaping "
        "(r' - r)/Vp (weight 1; on a captured episode it adds the constant (l - r0)/Vp); **every number "
        f"below is the true capture time** of `simulate` at dt = {dt} s on held-out starts (seeded, not seen in "
        "training), against `game_value` (the optimal capture time). Regret = capture time - value; "
        "stretch = survival - value, where survival is the capture time or max_time for an escape (so a "
        "lower bound there).",
        "",
        "## Trained evader against each pursuer",
        "",
        "| pursuer | evader | captured | mean capture time (s) | mean value (s) | mean stretch (s) | max regret (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    all_p = pursuers + (["visual-conventional"] if data["visual_available"] else [])
    for p in all_p:
        for e in ("trained", "random", "optimal"):
            key = f"{p}|{e}"
            if key not in ev:
                continue
            s = _row_summary(ev[key], max_time)
            lines.append(
                f"| {p} | {e} | {s['captured']}/{s['n']} | {_fmt(s['mean_capture_time'])} | "
                f"{_fmt(s['mean_value'])} | {_fmt(s['mean_stretch'], sign=True)} | {_fmt(s['max_regret'], sign=True)} |"
            )
    if not data["visual_available"]:
        lines += [
            "",
            "The visual pursuers (`policies.visual.VisualPursuer`) were not importable when this ran: not evaluated.",
        ]
    lines += ["", "Checks:"]
    checks = []
    for p in ("open-loop", "pure-pursuit"):
        t, r = _row_summary(ev[f"{p}|trained"], max_time), _row_summary(ev[f"{p}|random"], max_time)
        checks.append(
            (
                f"vs {p}: trained evader escapes {t['escaped']}/{t['n']}, mean stretch "
                f"{_fmt(t['mean_stretch'], sign=True)} s beyond the value (RandomEvader "
                f"{_fmt(r['mean_stretch'], sign=True)} s)",
                t["mean_stretch"] > 1.0,
            )
        )
    for p in ["feedback"] + (["visual-conventional"] if data["visual_available"] else []):
        tr, rnd = ev[f"{p}|trained"], ev[f"{p}|random"]
        worst = max((r["regret"] for r in tr if r["captured"]), default=math.inf)
        all_caught = all(r["captured"] for r in tr)
        mt = float(np.mean([abs(r["survival"] - r["game_value"]) for r in tr]))
        mr = float(np.mean([abs(r["survival"] - r["game_value"]) for r in rnd[: len(tr)]]))
        checks.append(
            (
                f"vs {p}: every start captured ({all_caught}), worst regret {_fmt(worst, 4, True)} s <= 2 dt = "
                f"{tol:g} s",
                all_caught and worst <= tol,
            )
        )
        checks.append(
            (
                f"vs {p}: mean |capture time - value| trained {mt:.3f} s < RandomEvader {mr:.3f} s",
                mt < mr,
            )
        )
    for text, ok in checks:
        lines.append(f"- {'PASS' if ok else 'FAIL'}: {text}")
    lines += [
        "",
        "## Per start against the feedback law (Theorem 1)",
        "",
        "| start (x, y) | value (s) | trained evader (s) | regret (s) | RandomEvader regret (s) "
        "| OptimalEvader regret (s) |",
        "|---|---|---|---|---|---|",
    ]
    for a, b, c in zip(ev["feedback|trained"], ev["feedback|random"], ev["feedback|optimal"], strict=True):
        lines.append(
            f"| ({a['start'][0]:+.2f}, {a['start'][1]:+.2f}) | {a['game_value']:.3f} | {_fmt(a['capture_time'])} | "
            f"{_fmt(a['regret'], sign=True)} | {_fmt(b['regret'], sign=True)} | {_fmt(c['regret'], sign=True)} |"
        )
    for p in ("open-loop", "pure-pursuit"):
        lines += [
            "",
            f"## Per start against the {p} pursuer",
            "",
            "| start (x, y) | value (s) | trained evader | RandomEvader | OptimalEvader |",
            "|---|---|---|---|---|",
        ]
        for a, b, c in zip(ev[f"{p}|trained"], ev[f"{p}|random"], ev[f"{p}|optimal"], strict=True):
            cells = [_fmt(r["capture_time"]) if r["captured"] else f"escaped (> {max_time:g})" for r in (a, b, c)]
            lines.append(
                f"| ({a['start'][0]:+.2f}, {a['start'][1]:+.2f}) | {a['game_value']:.3f} | " + " | ".join(cells) + " |"
            )
    lines += [
        "",
        "## Learned pursuers next to the optimal law",
        "",
        "`pursuer-random`: PPO trained against RandomEvader (native vector env); `pursuer-evader`: PPO trained "
        "against the feedback-trained evader. Each cell: captured / starts, mean capture time over the captured "
        "starts, and the mean regret (capture time - value) over them; 8 held-out starts.",
        "",
        "| evader | feedback law | " + " | ".join(learned) + " |",
        "|---|---|" + "---|" * len(learned),
    ]
    for e in evaders:
        cells = []
        for pname in ["feedback", *learned]:
            s = _row_summary(ev[f"P:{pname}|{e}"], max_time)
            cells.append(
                f"{s['captured']}/{s['n']}, {_fmt(s['mean_capture_time'])} s, "
                f"regret {_fmt(s['mean_regret'], sign=True)} s"
            )
        lines.append(f"| {e} | " + " | ".join(cells) + " |")
    lines += ["", "## Training runs", "", "| run | algo | steps | train wall (s) | last periodic eval (training dt) |"]
    lines.append("|---|---|---|---|---|")
    for name, m in meta.items():
        s = m["final_evaluation"]["summary"]
        lines.append(
            f"| {name} | {m['algo']} | {m['num_timesteps']} | {m['train_wall_time_s']:.0f} | captured "
            f"{s['captured']}/{s['n']}, mean stretch {_fmt(s['mean_stretch'], sign=True)} s |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
