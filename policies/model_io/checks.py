"""Small checks of JSON values (numbers, integers, exact keys) and the short descriptions their errors use."""

from __future__ import annotations

import math
from typing import Any


def _type(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean", type(None): "null"}.get(
        type(value), f"a {type(value).__name__}"
    )


def _short(value: Any, n: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= n else text[: n - 3] + "..."


def _number(value: Any, where: str, *, positive: bool = False, bound: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where} must be a number, got {_type(value)} {_short(value)}")
    try:
        x = float(value)
    except OverflowError as err:
        raise ValueError(f"{where} is too large: {_short(value)}") from err
    if not math.isfinite(x):
        raise ValueError(f"{where} must be finite, got {_short(value)}")
    if positive and x <= 0:
        raise ValueError(f"{where} must be positive, got {_short(value)}")
    if bound is not None and abs(x) > bound:
        raise ValueError(f"{where} must lie within +-{bound:g}, got {_short(value)}")
    return x


def _integer(value: Any, where: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{where} must be an integer, got {_type(value)} {_short(value)}")
    if not lo <= value <= hi:
        raise ValueError(f"{where} must lie in [{lo}, {hi}], got {_short(value)}")
    return value


def _exact_keys(d: dict[str, Any], keys: tuple[str, ...], where: str) -> None:
    missing = [k for k in keys if k not in d]
    unknown = sorted(str(k) for k in d if k not in keys)
    if missing or unknown:
        raise ValueError(
            f"{where}: missing keys {missing or 'none'}, unknown keys {_short(unknown)}; expected {list(keys)}"
        )


MAX_CNN_LAYERS = 4
MAX_CNN_CHANNELS = 128
MAX_FEATURES_DIM = 1024


def check_strip_cnn_kwargs(width: Any, channels: Any, features_dim: Any, where: str = "StripCNN") -> None:
    """Raise ValueError unless `policies.strip_cnn.StripCNN`'s keywords are integers within the safe loader's
    bounds (a hostile metadata file could ask for a huge network)."""
    _integer(width, f"{where}: width", 8, 4096)
    if not isinstance(channels, list) or not 1 <= len(channels) <= MAX_CNN_LAYERS:
        raise ValueError(f"{where}: channels must be a list of 1 to {MAX_CNN_LAYERS} widths, got {_short(channels)}")
    for i, c in enumerate(channels):
        _integer(c, f"{where}: channels[{i}]", 1, MAX_CNN_CHANNELS)
    _integer(features_dim, f"{where}: features_dim", 1, MAX_FEATURES_DIM)
