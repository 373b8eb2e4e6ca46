"""Thin entry point: `pursuit-env benchmark soak` (`pursuit_env.experiments.soak`)."""

from pursuit_env.experiments.soak import main

if __name__ == "__main__":
    raise SystemExit(main())
