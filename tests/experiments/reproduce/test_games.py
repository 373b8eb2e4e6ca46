"""Tests of pursuit_env.experiments.reproduce.games: the players of the experiments."""

from __future__ import annotations

import pytest

from pursuit_env.experiments.reproduce import games


def test_unknown_kinds_raise() -> None:
    with pytest.raises(ValueError, match="evader"):
        games.make_evader("sneaky")
    with pytest.raises(ValueError, match="camera"):
        games.default_camera("fisheye")
