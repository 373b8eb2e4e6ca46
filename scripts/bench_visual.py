"""Thin entry point: `pursuit-env benchmark visual` (`pursuit_env.experiments.bench_visual`)."""

from pursuit_env.experiments.bench_visual import main

if __name__ == "__main__":
    raise SystemExit(main())
