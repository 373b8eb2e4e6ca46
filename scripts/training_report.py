"""Thin entry point: `pursuit-env training-report` (`pursuit_env.experiments.training.training_report`)."""

from pursuit_env.experiments.training.training_report import main

if __name__ == "__main__":
    raise SystemExit(main())
