"""The layering of docs/architecture.md: imports run one way, from the composition root down to the core.

Every import statement of every module (function-level ones included) is read from the source with `ast` and
checked against the layer table; a subprocess then imports each core module alone and checks that no higher
layer was loaded as a side effect (package ``__init__`` files included).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

LAYERS: list[tuple[str, tuple[str, ...]]] = [
    ("params", ("pursuit_env.params",)),
    ("game", ("pursuit_env.game",)),
    ("cameras", ("pursuit_env.cameras",)),
    ("vision", ("pursuit_env.vision",)),
    ("sensing", ("pursuit_env.sensing",)),
    ("envs", ("pursuit_env.envs",)),
    ("policies", ("policies",)),
    (
        "composition root",
        (
            "pursuit_env.experiments",
            "pursuit_env.registration",
            "pursuit_env.cli",
            "pursuit_env.rllib",
            "pursuit_env.__main__",
            "pursuit_env",  # the package facade: exports and registration on import
        ),
    ),
    ("scripts", ("scripts",)),
]
"""Layers, lowest first; a module may import its own layer and those below it, never one above."""

CORE = ("params", "game", "cameras", "vision", "sensing", "envs")


def layer_of(module: str) -> int | None:
    """Index in LAYERS of a project module (longest matching prefix), None for third-party modules."""
    best, best_len = None, -1
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best_len:
                best, best_len = i, len(p)
    return best


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``path``, relative imports resolved."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
            out.append((node.lineno, base))
            # "from pkg import submodule" imports the submodule too
            out += [(node.lineno, f"{base}.{alias.name}") for alias in node.names if alias.name != "*"]
    return out


def project_files() -> list[Path]:
    files = []
    for top in ("pursuit_env", "policies", "scripts"):
        files += sorted((ROOT / top).rglob("*.py"))
    return files


def violations() -> list[str]:
    found = []
    for path in project_files():
        own = layer_of(module_name(path))
        assert own is not None, f"{path} is in no layer: add it to LAYERS"
        for line, name in imported_modules(path):
            other = layer_of(name)
            if other is not None and other > own:
                found.append(
                    f"{path.relative_to(ROOT)}:{line}: {LAYERS[own][0]} imports {name} ({LAYERS[other][0]})"
                )
    return found


def test_no_module_imports_a_higher_layer() -> None:
    assert violations() == []


def test_the_checker_catches_an_upward_import(tmp_path: Path) -> None:
    """The rule is live: a core module importing policies, or vision importing envs, is a violation."""
    bad = ROOT / "pursuit_env" / "game" / "_layering_probe.py"
    bad.write_text("def f():\n    from policies.registry import make_pursuer\n    from ..envs import spaces\n")
    try:
        found = violations()
    finally:
        bad.unlink()
    assert any("_layering_probe.py:2: game imports policies.registry (policies)" in v for v in found)
    assert any("_layering_probe.py:3: game imports pursuit_env.envs (envs)" in v for v in found)


def test_scripts_is_not_an_installed_package() -> None:
    """scripts/ holds thin entry points only: no __init__.py and not in the distribution's packages."""
    assert not (ROOT / "scripts" / "__init__.py").exists()
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert 'include = ["pursuit_env*", "policies*"]' in pyproject
    for path in (ROOT / "scripts").glob("*.py"):
        code = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith(("#", '"""'))]
        assert len(code) <= 4, f"{path.name} is more than a thin entry point"


@pytest.mark.parametrize(
    "module",
    [
        "pursuit_env.params",
        "pursuit_env.envs.simulate",
        "pursuit_env.game.engine",
        "pursuit_env.cameras",
        "pursuit_env.vision.trifocal",
        "pursuit_env.vision.calibration",
        "pursuit_env.sensing",
        "pursuit_env.envs.vector",
        "pursuit_env.envs.single_agent",
        "pursuit_env",
    ],
)
def test_importing_the_core_loads_no_higher_layer(module: str) -> None:
    code = (
        f"import sys, {module}\n"
        "bad = sorted(m for m in sys.modules if m == 'policies' or m.startswith(('policies.', "
        "'pursuit_env.experiments', 'scripts', 'ray')))\n"
        "print(bad)\n"
        "raise SystemExit(1 if bad else 0)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


def test_every_core_layer_is_below_policies() -> None:
    names = [name for name, _ in LAYERS]
    assert names.index("policies") > max(names.index(c) for c in CORE)
