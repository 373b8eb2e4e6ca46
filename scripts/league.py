"""Thin entry point: `pursuit-env benchmark league` (`pursuit_env.experiments.league`)."""

from pursuit_env.experiments.league import main

if __name__ == "__main__":
    raise SystemExit(main())
