"""Thin entry point: `pursuit-env study accuracy-trifocal` (`pursuit_env.experiments.studies.accuracy_trifocal`)."""

from pursuit_env.experiments.studies.accuracy_trifocal import main

if __name__ == "__main__":
    raise SystemExit(main())
