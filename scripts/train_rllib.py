"""Thin entry point: `pursuit-env train-rllib` (`pursuit_env.experiments.training.train_rllib`)."""

from pursuit_env.experiments.training.train_rllib import main

if __name__ == "__main__":
    raise SystemExit(main())
