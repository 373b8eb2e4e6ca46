"""The experiments: the composition root that wires the core (game, cameras, vision, envs) to `policies`.

The paper's reproduction (`reproduce`), the league and the speed benchmark (`benchmark`), SB3 and RLlib
training (`training`), and the studies (`studies`). The ``pursuit-env`` CLI calls their ``main(argv)``;
``scripts/`` holds thin runnable entry points to the same functions.
"""
