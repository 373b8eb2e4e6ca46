"""Thin entry point: `pursuit-env train-evader` (`pursuit_env.experiments.training.train_evader`)."""

from pursuit_env.experiments.training.train_evader import main

if __name__ == "__main__":
    raise SystemExit(main())
