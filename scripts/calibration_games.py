"""Thin entry point: `pursuit-env study calibration-games` (`pursuit_env.experiments.studies.calibration_games`)."""

from pursuit_env.experiments.studies.calibration_games import main

if __name__ == "__main__":
    raise SystemExit(main())
