"""The declared version of the computation, by which stored results and cached geometry go stale.

A result is stale when what it would be computed from changed: its data rows (see
:func:`gripdb.jobs.service.stale_reasons`) or the computation. The computation's version is
declared here, not derived from the bytes of the source, so a comment, a rename or a module moved
to another file changes nothing stored, while a change of what is computed changes it:

- :data:`GEOMETRY_VERSION` — mesh and geometry parameters → part geometry (docs/model.md §6.1–6.6:
  mass points, PCA frame, projection, graspable area, surface classes). Keys the geometry cache.
- :data:`MODEL_VERSION` — part geometry and data → answer (§1–§5, §6.7–6.9: segmentation,
  placement, robustness, load distribution, dead volume, leakage, the cycle, the grid, the choice).

**Bump** the version whose outputs can change, in the same commit as the change. The guard is
``tests/test_computation_version.py``: it recomputes a fixed set of reference computations and
fails when their outputs differ from those recorded for the declared versions
(``tests/data/computation_reference.json``), so an unannounced change of the numbers cannot pass;
``python -m tests.computation_reference`` records the outputs anew after a bump.
"""

from __future__ import annotations

from gripdb import __version__

GEOMETRY_VERSION = "g2"
MODEL_VERSION = "m4"


def geometry_version() -> str:
    """The version cached geometry is valid for."""
    return GEOMETRY_VERSION


def code_version() -> str:
    """The version a dimensioning result records as ``code_version``: the computation's, geometry
    and model (the package version is recorded beside it as ``package_version``, and does not make
    anything stale)."""
    return f"{GEOMETRY_VERSION}.{MODEL_VERSION}"


def package_version() -> str:
    return __version__
