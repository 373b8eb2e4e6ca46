"""Thin entry point: `pursuit-env reproduce` (`pursuit_env.experiments.reproduce.job`)."""

from pursuit_env.experiments.reproduce.job import main

if __name__ == "__main__":
    raise SystemExit(main())
