"""Thin entry point: `pursuit-env study boundary-layer` (`pursuit_env.experiments.studies.boundary_layer`)."""

from pursuit_env.experiments.studies.boundary_layer import main

if __name__ == "__main__":
    raise SystemExit(main())
