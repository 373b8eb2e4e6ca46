"""Thin entry point: `pursuit-env study calibration` (`pursuit_env.experiments.studies.calibration_study`)."""

from pursuit_env.experiments.studies.calibration_study import main

if __name__ == "__main__":
    raise SystemExit(main())
