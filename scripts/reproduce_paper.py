"""Thin entry point: `pursuit-env reproduce` (`pursuit_env.experiments.reproduce_paper`)."""

from pursuit_env.experiments.reproduce_paper import main

if __name__ == "__main__":
    raise SystemExit(main())
