"""Thin entry point: `pursuit-env study accuracy-sensing` (`pursuit_env.experiments.studies.accuracy_sensing`)."""

from pursuit_env.experiments.studies.accuracy_sensing import main

if __name__ == "__main__":
    raise SystemExit(main())
