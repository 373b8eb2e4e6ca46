"""Command-line building blocks shared by the experiments: checked argument types, output folders, strict JSON.

Every command's parser is made with `command_parser` (descriptions without markup, every option's default in
its help), and its arguments use the types here, so that a bad value ends in a one-line error naming the option
rather than a traceback deep in a run.
"""

from __future__ import annotations

import argparse
import json
import math
import textwrap
from pathlib import Path
from typing import Any


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Shows every option's default, and the description as written (paragraphs kept)."""


def command_parser(prog: str, description: str | None) -> argparse.ArgumentParser:
    """The parser of one command: ``description`` is the module docstring (its ``code`` marks removed)."""
    text = textwrap.dedent(description or "").strip().replace("``", "").replace("`", "")
    return argparse.ArgumentParser(prog=prog, description=text, formatter_class=HelpFormatter)


def _number(kind: type, test: Any, what: str) -> Any:
    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError as err:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from err
        if not (math.isfinite(value) and test(value)):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    parse.__name__ = what  # argparse names the type in its messages
    return parse


positive_int = _number(int, lambda v: v > 0, "a positive integer")
non_negative_int = _number(int, lambda v: v >= 0, "a non-negative integer")
positive_float = _number(float, lambda v: v > 0, "a positive number")
non_negative_float = _number(float, lambda v: v >= 0, "a non-negative number")
finite_float = _number(float, lambda v: True, "a finite number")


def pursuer_spec(text: str) -> str:
    """A pursuer name of `policies.registry` (``NAME[:ARG]``), checked without building it."""
    from policies.registry import check_pursuer_spec

    try:
        check_pursuer_spec(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from err
    return text


def evader_spec(text: str) -> str:
    """An evader name of `policies.registry` (``NAME[:ARG]``), checked without building it."""
    from policies.registry import check_evader_spec

    try:
        check_evader_spec(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from err
    return text


def add_overwrite(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--overwrite", action="store_true", help="replace the outputs of an earlier run in --out")


def prepare_output(parser: argparse.ArgumentParser, out: Path | str, overwrite: bool, outputs: list[str]) -> Path:
    """Create the output folder ``out``; refuse (a parser error) when it is a file, cannot be created, or
    already holds any of ``outputs`` (names or glob patterns) and ``overwrite`` is not set."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        parser.error(f"--out {str(out)!r} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        parser.error(f"--out {str(out)!r} cannot be created: {err.strerror or err}")
    found = sorted({p.name for pattern in outputs for p in path.glob(pattern)})
    if found and not overwrite:
        parser.error(
            f"--out {str(out)!r} already holds {', '.join(found[:4])}{' ...' if len(found) > 4 else ''} from an "
            "earlier run; pass --overwrite to replace them, or choose another --out"
        )
    return path


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float (NaN, +-inf) replaced by None, for strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def dumps_strict(value: Any, **kwargs: Any) -> str:
    """JSON that every parser reads: non-finite numbers become null (bare NaN is not JSON)."""
    return json.dumps(json_safe(value), allow_nan=False, **kwargs)


__all__ = [
    "HelpFormatter",
    "add_overwrite",
    "command_parser",
    "dumps_strict",
    "evader_spec",
    "finite_float",
    "json_safe",
    "non_negative_float",
    "non_negative_int",
    "positive_float",
    "positive_int",
    "prepare_output",
    "pursuer_spec",
]
