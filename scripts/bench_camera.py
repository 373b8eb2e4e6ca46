"""Thin entry point: `pursuit-env benchmark camera` (`pursuit_env.experiments.bench_camera`)."""

from pursuit_env.experiments.bench_camera import main

if __name__ == "__main__":
    raise SystemExit(main())
