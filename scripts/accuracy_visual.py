"""Thin entry point: `pursuit-env study accuracy-visual` (`pursuit_env.experiments.studies.accuracy_visual`)."""

from pursuit_env.experiments.studies.accuracy_visual import main

if __name__ == "__main__":
    raise SystemExit(main())
