"""Thin entry point: `pursuit-env benchmark speed` (`pursuit_env.experiments.speed`)."""

from pursuit_env.experiments.speed import main

if __name__ == "__main__":
    raise SystemExit(main())
