"""Stale by what is computed: the declared computation versions (gripdb/provenance.py) must change
whenever the outputs of the computation change, and only then.

The reference computations of ``tests/computation_reference.py`` are run again and compared with
the outputs recorded for the declared versions. A difference while the versions are unchanged is
a change of the numbers that stored results would not notice; a record for other versions than the
declared ones means the outputs were not recorded after a bump.
"""

from __future__ import annotations

import copy
import json
import math
from typing import Any

import pytest

from gripdb import provenance
from tests import computation_reference as reference

#: Floats agree to this relative tolerance: the same code on another CPU may round the last bits of
#: a BLAS or SIMD result differently; a change of the computation moves them by far more.
RTOL = 1e-9


def differences(recorded: Any, now: Any, path: str = "") -> list[str]:
    """Where two JSON-like trees differ: floats beyond RTOL, anything else unequal."""
    if isinstance(recorded, dict) and isinstance(now, dict):
        out = [f"{path}.{k}: only in one" for k in sorted(set(recorded) ^ set(now))]
        for key in sorted(set(recorded) & set(now)):
            out += differences(recorded[key], now[key], f"{path}.{key}")
        return out
    if isinstance(recorded, list) and isinstance(now, list):
        if len(recorded) != len(now):
            return [f"{path}: length {len(recorded)} → {len(now)}"]
        return [d for i, (a, b) in enumerate(zip(recorded, now)) for d in differences(a, b, f"{path}[{i}]")]
    numbers = (int, float)
    if isinstance(recorded, numbers) and isinstance(now, numbers) and not isinstance(recorded, bool) \
            and not isinstance(now, bool):
        if math.isclose(recorded, now, rel_tol=RTOL, abs_tol=1e-12):
            return []
        return [f"{path}: {recorded!r} → {now!r}"]
    return [] if recorded == now else [f"{path}: {recorded!r} → {now!r}"]


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    return json.loads(reference.RECORD.read_text())


def test_the_record_is_of_the_declared_versions(recorded):
    declared = (provenance.GEOMETRY_VERSION, provenance.MODEL_VERSION)
    assert (recorded["geometry_version"], recorded["model_version"]) == declared, (
        "gripdb/provenance.py declares other versions than the recorded outputs: run "
        "`python -m tests.computation_reference` to record the outputs of the new versions")


def test_geometry_outputs_are_those_of_the_declared_version(recorded):
    changed = differences(recorded["geometry"], reference.geometry_outputs())
    assert changed == [], ("the geometry's outputs changed while GEOMETRY_VERSION did not: bump it in "
                           f"gripdb/provenance.py (cached geometry would be reused wrongly): {changed[:10]}")


def test_model_outputs_are_those_of_the_declared_version(recorded):
    changed = differences(recorded["model"], reference.model_outputs())
    assert changed == [], ("the model's outputs changed while MODEL_VERSION did not: bump it in "
                           f"gripdb/provenance.py (stored results would not go stale): {changed[:10]}")


def test_a_change_of_one_number_is_found(recorded):
    # the comparison is what the guard rests on: a relative change of 1e-7 in one deep float is
    # found, the same number rounded in its last bit is not
    changed = copy.deepcopy(recorded["model"])
    best = changed["load_mode"]["best"]
    best["air_consumption_l"] *= 1 + 1e-7
    assert differences(recorded["model"], changed) == [
        f".load_mode.best.air_consumption_l: {recorded['model']['load_mode']['best']['air_consumption_l']!r} → "
        f"{best['air_consumption_l']!r}"]
    best["air_consumption_l"] = math.nextafter(recorded["model"]["load_mode"]["best"]["air_consumption_l"], 1.0)
    assert differences(recorded["model"], changed) == []
    changed["load_mode"]["best"]["minimum_mbar"] = None
    assert len(differences(recorded["model"], changed)) == 1
