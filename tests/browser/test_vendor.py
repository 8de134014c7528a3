"""The vendored front-end files are the build of the committed lock file (issue 17: "a check that
the build is current"): every file ``frontend/vendor.mjs`` copies is in ``frontend/vendor-manifest.json``
with its sha256, the package versions of the manifest are those ``frontend/package-lock.json``
locks and ``frontend/package.json`` pins, and no file lies in the vendor directories that the
manifest does not name. After changing a pin: ``cd frontend && npm install && npm run vendor``."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FRONTEND = ROOT / "frontend"
VENDOR_DIRS = (ROOT / "service" / "static" / "vendor", ROOT / "tests" / "browser" / "vendor")


def _manifest() -> dict:
    return json.loads((FRONTEND / "vendor-manifest.json").read_text())["files"]


def test_every_vendored_file_has_the_sha256_of_the_manifest():
    files = _manifest()
    assert len(files) >= 9
    for relative, entry in files.items():
        path = ROOT / relative
        assert path.is_file(), f"{relative} is in the manifest but missing: run frontend/vendor.mjs"
        assert hashlib.sha256(path.read_bytes()).hexdigest() == entry["sha256"], \
            f"{relative} differs from the copy vendor.mjs made of {entry['package']} {entry['version']}"


def test_the_vendor_directories_hold_only_the_manifests_files():
    named = {ROOT / relative for relative in _manifest()}
    present = {p for d in VENDOR_DIRS for p in d.rglob("*") if p.is_file()}
    assert present - named == set(), "files in the vendor directories that vendor.mjs did not copy"


def test_the_manifest_versions_are_the_locked_and_pinned_ones():
    lock = json.loads((FRONTEND / "package-lock.json").read_text())["packages"]
    pins = json.loads((FRONTEND / "package.json").read_text())["devDependencies"]
    versions = {entry["package"]: entry["version"] for entry in _manifest().values()}
    assert set(versions) == set(pins) == {"three", "axe-core"}
    for package, version in versions.items():
        assert re.fullmatch(r"\d+\.\d+\.\d+", pins[package]), f"{package} is not pinned exactly: {pins[package]}"
        assert pins[package] == version, f"package.json pins {package} {pins[package]}, the vendored copy is {version}"
        assert lock[f"node_modules/{package}"]["version"] == version, f"the lock file's {package} is not the vendored one"
        assert lock[f"node_modules/{package}"]["integrity"].startswith("sha512-")


def test_the_vendored_three_js_names_the_pinned_revision():
    # three.js states its revision in the build (REVISION = '187' for 0.187.0): the copy is that release
    version = _manifest()["service/static/vendor/three/build/three.core.js"]["version"]
    core = (ROOT / "service/static/vendor/three/build/three.core.js").read_text()
    assert f"const REVISION = '{version.split('.')[1]}'" in core
    axe = (ROOT / "tests/browser/vendor/axe-core/axe.min.js").read_text()[:400]
    assert f"axe v{_manifest()['tests/browser/vendor/axe-core/axe.min.js']['version']}" in axe


def test_the_package_data_globs_ship_every_file_of_the_page():
    """pyproject.toml's package data for ``service`` names every file under service/static, so a
    wheel (and the Docker image, which installs one) serves the same page as a checkout. (A wheel
    built on 2026-12-17 held all 17 files.)"""
    import tomllib

    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["service"]
    service = ROOT / "service"
    shipped = {p for pattern in patterns for p in service.glob(pattern) if p.is_file()}
    present = {p for p in (service / "static").rglob("*") if p.is_file()}
    assert present and present == shipped, sorted(str(p.relative_to(service)) for p in present ^ shipped)
