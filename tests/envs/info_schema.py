"""Shared check of the per-step info schema (`spaces.INFO_FIELDS`) of the parallel and single-agent envs."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pursuit_env.envs import spaces as sp
from pursuit_env.game import partition

# The Python types behind the dtypes: Gymnasium's SyncVectorEnv builds its info arrays from type(value).
INFO_TYPES = {"reduced_state": np.ndarray, "region": np.int8, "time": float, "captured": bool, "capture_time": float}


def assert_info_schema(info: dict[str, Any]) -> None:
    """One info dict has exactly the keys, types, dtypes and shapes of INFO_FIELDS, and consistent values."""
    assert set(info) == set(sp.INFO_FIELDS), f"info keys {sorted(info)} != INFO_FIELDS {sorted(sp.INFO_FIELDS)}"
    for key, field in sp.INFO_FIELDS.items():
        value = info[key]
        assert type(value) is INFO_TYPES[key], f"info[{key!r}] is a {type(value).__name__}"
        a = np.asarray(value)
        assert (a.dtype, a.shape) == (field.dtype, field.shape), f"info[{key!r}]: {a.dtype} {a.shape} != {field}"
    assert 0 <= info["region"] < len(sp.REGION_NAMES)
    captured = info["captured"]
    assert captured == (info["region"] == partition.REGION_CAPTURED)
    if captured:
        assert info["capture_time"] == info["time"]
    else:
        assert info["capture_time"] == math.inf
    assert np.all(np.isfinite(info["reduced_state"])) and math.isfinite(info["time"]) and info["time"] >= 0
