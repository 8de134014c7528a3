"""The numeric core imports neither the web framework nor the ORM (STYLE.md)."""

from __future__ import annotations

import ast
from pathlib import Path

import gripdb.core

FORBIDDEN = ("fastapi", "starlette", "sqlalchemy", "service")


def _imports(path: Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_core_imports_no_web_or_orm_module():
    core_dir = Path(gripdb.core.__file__).parent
    files = sorted(core_dir.rglob("*.py"))
    assert files, "the core package has no modules?"
    offenders = [(str(f.relative_to(core_dir)), name) for f in files for name in _imports(f)
                 if name.split(".")[0] in FORBIDDEN]
    assert offenders == []


def test_architecture_check_detects_a_forbidden_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import numpy\nfrom sqlalchemy.orm import Session\n")
    assert [n for n in _imports(bad) if n.split(".")[0] in FORBIDDEN] == ["sqlalchemy.orm"]
