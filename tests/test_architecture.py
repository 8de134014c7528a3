"""The layering service → gripdb → gripdb.core, checked by import-linter (its contracts are in
pyproject.toml; relative imports count as any other), and the contract kept complete."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import gripdb

ROOT = Path(__file__).resolve().parent.parent
LINT_IMPORTS = str(Path(sys.executable).parent / "lint-imports")


def _lint(config: Path) -> subprocess.CompletedProcess:
    return subprocess.run([LINT_IMPORTS, "--config", str(config), "--no-cache"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


def test_import_contracts_are_kept():
    result = _lint(ROOT / "pyproject.toml")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


def test_import_linter_sees_a_relative_import_upwards(tmp_path):
    # a copy of the two packages with one relative import from the core up into the domain: the
    # contracts must break on it (the old AST check looked at absolute imports only)
    for name in ("gripdb", "service"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "gripdb" / "core" / "leak.py").write_text("from .. import provenance\n")
    config = tmp_path / "pyproject.toml"
    config.write_text((ROOT / "pyproject.toml").read_text())
    result = subprocess.run([LINT_IMPORTS, "--config", str(config), "--no-cache"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=300, env={"PYTHONPATH": str(tmp_path),
                                                                                "PATH": "/usr/bin:/bin"})
    assert result.returncode != 0
    assert "gripdb.core.leak -> gripdb.provenance" in result.stdout


def test_the_core_contract_names_every_other_part_of_gripdb():
    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    forbidden = next(c for c in contracts if c["name"] == "the numeric core imports nothing else of gripdb")
    package = Path(gripdb.__file__).parent
    modules = {f"gripdb.{p.stem}" for p in package.glob("*.py") if p.stem != "__init__"}
    modules |= {f"gripdb.{p.name}" for p in package.iterdir() if (p / "__init__.py").exists()}
    missing = sorted(modules - {"gripdb.core"} - set(forbidden["forbidden_modules"]))
    assert missing == [], f"add {missing} to the core contract in pyproject.toml"
