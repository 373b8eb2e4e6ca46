"""Thin entry point: `pursuit-env benchmark ray-speedup` (`pursuit_env.experiments.league_ray`)."""

from pursuit_env.experiments.league_ray import main

if __name__ == "__main__":
    raise SystemExit(main())
