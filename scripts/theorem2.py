"""Thin entry point: `pursuit-env study theorem2` (`pursuit_env.experiments.studies.theorem2`)."""

from pursuit_env.experiments.studies.theorem2 import main

if __name__ == "__main__":
    raise SystemExit(main())
