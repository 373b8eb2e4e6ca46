"""Thin entry point: `pursuit-env train-pursuer` (`pursuit_env.experiments.training.train_pursuer`)."""

from pursuit_env.experiments.training.train_pursuer import main

if __name__ == "__main__":
    raise SystemExit(main())
