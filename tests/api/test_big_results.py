"""Big results (issue 16): gzip when asked, a summary view without the grids, one
configuration's grid, and the ETag responses that gzip leaves alone.

A finished job's GET was 8.6 MB, never compressed, and could not leave the grids out."""

from __future__ import annotations

import gzip
import json

import pytest

from service.compression import MINIMUM_SIZE, accepts_gzip
from tests.api.test_dimensionings_api import SMALL_GA, job_body, wait_done
from tests.api.test_parts_api import upload
from tests.conftest import WRITE
from tests.meshes import plate, stl_bytes

IDENTITY = {"Accept-Encoding": "identity"}
GZIP = {"Accept-Encoding": "gzip"}


def raw_get(client, url: str, headers: dict, params: dict | None = None):
    """The response with its body as sent (not decoded by the client): (response, bytes)."""
    with client.stream("GET", url, headers=headers, params=params) as resp:
        return resp, b"".join(resp.iter_raw())


def test_the_example_jobs_summary_is_small_and_its_full_result_compresses(client, settings):
    from gripdb.parts.seed import seed_example_part

    seed_example_part(settings, client.app.state.session_factory, quiet=True)
    part = client.get("/v1/parts").json()["items"][0]
    # the README's example job, with the default pressure grid (51 × 70 cells per configuration and
    # ejector) and a small GA: the size of the answer is the grid's, not the GA's
    body = {"part_id": part["id"], "cup_counts": [3, 4, 5], "diameters_mm": [30.0, 40.0, 50.0],
            "reference": {"cup_count": 3, "diameter_mm": 30.0, "target_mbar": 600.0}, "ga": SMALL_GA,
            "segmentation_variants": 2, "robustness_samples": 50}
    job_id = client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"]
    # while it runs, a grid is a 409 that says when to ask again
    early = client.get(f"/v1/dimensionings/{job_id}/configurations/0/grid")
    assert early.status_code == 409 and early.headers["Retry-After"] == "2", early.text
    assert wait_done(client, job_id, 600)["status"] == "succeeded"

    full_resp, full_bytes = raw_get(client, f"/v1/dimensionings/{job_id}", IDENTITY)
    assert "content-encoding" not in full_resp.headers
    full = json.loads(full_bytes)
    n_ejectors = client.get("/v1/ejectors").json()["total"]
    placed = [c for c in full["result"]["configurations"] if c["feasible"]]
    assert len(placed) >= 6 * n_ejectors and len(full["result"]["reference_configurations"]) == n_ejectors
    assert all(len(c["grid"]["target_mbar"]) == 51 and len(c["grid"]["minimum_mbar"]) == 70 for c in placed)
    assert len(full_bytes) > 2_000_000

    # the summary: every field but the grids, under 100 kB
    summary_resp, summary_bytes = raw_get(client, f"/v1/dimensionings/{job_id}?view=summary", IDENTITY)
    assert summary_resp.status_code == 200 and len(summary_bytes) < 100_000, len(summary_bytes)
    summary = json.loads(summary_bytes)
    for entry in summary["result"]["configurations"] + summary["result"]["reference_configurations"]:
        assert entry["grid"] is None
    assert client.get(f"/v1/dimensionings/{job_id}/results?view=summary").json()[0]["result"] == summary["result"]
    for entry in full["result"]["configurations"] + full["result"]["reference_configurations"]:
        del entry["grid"]
    for entry in summary["result"]["configurations"] + summary["result"]["reference_configurations"]:
        del entry["grid"]
    assert summary == full      # nothing else left out

    # gzip when asked: the same JSON, a fraction of the bytes
    zipped_resp, zipped_bytes = raw_get(client, f"/v1/dimensionings/{job_id}", GZIP)
    assert zipped_resp.headers["content-encoding"] == "gzip"
    assert "accept-encoding" in zipped_resp.headers["vary"].lower()
    assert len(zipped_bytes) < len(full_bytes) / 10, (len(zipped_bytes), len(full_bytes))
    assert gzip.decompress(zipped_bytes) == full_bytes
    # a client refusing gzip by its q-value gets it unencoded
    refused, refused_bytes = raw_get(client, f"/v1/dimensionings/{job_id}", {"Accept-Encoding": "gzip;q=0, br"})
    assert "content-encoding" not in refused.headers and refused_bytes == full_bytes

    # one configuration's grid, by its position in the full result's lists
    for key, path in (("configurations", "configurations"), ("reference_configurations", "reference-configurations")):
        entries = json.loads(full_bytes)["result"][key]
        placed_at = [i for i, e in enumerate(entries) if e["feasible"]]
        for index in (placed_at[0], placed_at[-1]):
            grid = client.get(f"/v1/dimensionings/{job_id}/{path}/{index}/grid")
            assert grid.status_code == 200 and grid.json() == entries[index]["grid"]
        beyond = client.get(f"/v1/dimensionings/{job_id}/{path}/{len(entries)}/grid")
        assert beyond.status_code == 404 and beyond.headers["content-type"] == "application/problem+json"
        assert beyond.json()["errors"] == [{"field": "index", "value": len(entries), "problem": "no such configuration",
                                            "limit": {"lt": len(entries)}}]
    assert client.get("/v1/dimensionings/no-such-job/configurations/0/grid").status_code == 404


def test_a_configuration_that_was_not_placed_has_no_grid(client):
    # On a 100 × 100 mm plate the centres of 50 mm cups (5 mm edge margin, 2 mm tolerance zone)
    # lie in a 36 × 36 mm square: one cup fits, three cups 50 mm apart do not (the square's
    # diagonal is 51 mm, and three points pairwise 50 mm apart need a 50 mm side). The three are
    # listed, not placed.
    part_id = upload(client, stl_bytes(plate(100.0, 100.0)), roughness_rz_um=2.0, mass_kg=0.5).json()["id"]
    ejector_id = client.get("/v1/ejectors").json()["items"][0]["id"]
    body = job_body(part_id, cup_counts=[1, 3], diameters_mm=[50.0], ejector_ids=[ejector_id],
                    reference={"cup_count": 1, "diameter_mm": 50.0, "target_mbar": 600.0})
    job = wait_done(client, client.post("/v1/dimensionings", json=body, headers=WRITE).json()["id"])
    assert job["status"] == "succeeded", job["error"]
    configs = job["result"]["configurations"]
    assert [(c["cup_count"], c["feasible"]) for c in configs] == [(1, True), (3, False)]
    unplaced, placed = [1], [0]
    resp = client.get(f"/v1/dimensionings/{job['id']}/configurations/{unplaced[0]}/grid")
    assert resp.status_code == 404 and "could not be placed" in resp.json()["detail"]
    assert client.get(f"/v1/dimensionings/{job['id']}/configurations/{placed[0]}/grid").status_code == 200


def test_responses_with_an_etag_are_never_gzip_encoded(client):
    # a strong ETag names one representation (RFC 9110 §8.8.3) and comes back in If-Match: the
    # row is sent unencoded, however large, while a list of the same row is compressed
    gripper = client.get("/v1/grippers").json()["items"][0]
    url = f"/v1/grippers/{gripper['id']}"
    etag = client.get(url).headers["ETag"]
    notes = "measured on the lab's rig, " * 100
    patched = client.patch(url, json={"notes": notes}, headers={**WRITE, "If-Match": etag, **GZIP})
    assert patched.status_code == 200 and "content-encoding" not in patched.headers
    resp, body = raw_get(client, url, GZIP)
    assert len(body) > 2 * MINIMUM_SIZE and "content-encoding" not in resp.headers
    assert resp.headers["ETag"] == patched.headers["ETag"] != etag and json.loads(body)["notes"] == notes
    listing, listing_body = raw_get(client, "/v1/grippers", GZIP, params={"name": gripper["name"]})
    assert listing.headers["content-encoding"] == "gzip" and "etag" not in listing.headers
    assert json.loads(gzip.decompress(listing_body))["items"][0]["notes"] == notes
    # and the ETag still writes
    again = client.patch(url, json={"notes": "x"}, headers={**WRITE, "If-Match": resp.headers["ETag"], **GZIP})
    assert again.status_code == 200


def test_a_small_answer_and_a_png_are_sent_as_they_are(client):
    small, body = raw_get(client, "/healthz", GZIP)
    assert len(body) < MINIMUM_SIZE and "content-encoding" not in small.headers
    part_id = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]
    png, png_bytes = raw_get(client, f"/v1/parts/{part_id}/preview.png", GZIP)
    assert png.headers["content-type"] == "image/png" and "content-encoding" not in png.headers
    assert png_bytes.startswith(b"\x89PNG\r\n\x1a\n")
    # a problem document is compressed like any JSON when it is large enough
    problem, problem_body = raw_get(client, "/v1/grippers?" + "&".join(f"x{i}=1" for i in range(60)), GZIP)
    assert problem.status_code == 422 and problem.headers["content-encoding"] == "gzip"
    assert len(json.loads(gzip.decompress(problem_body))["errors"]) == 60


@pytest.mark.parametrize(("header", "accepted"), [
    ("gzip", True), ("GZip", True), ("gzip, deflate, br", True), ("br;q=1.0, gzip;q=0.5", True),
    ("gzip;q=0", False), ("gzip; q=0.000", False), ("*", True), ("*;q=0", False), ("*, gzip;q=0", False),
    ("*;q=0, gzip", True), ("identity", False), ("", False), ("x-gzip", True), ("br", False),
    ("gzip;q=abc", False),
])
def test_accept_encoding_is_read_by_its_q_values(header, accepted):
    # RFC 9110 §12.5.3: q=0 is "not acceptable"; "*" matches any coding not listed
    assert accepts_gzip(header) is accepted


def test_a_result_stored_by_an_earlier_version_is_served_with_nulls_and_its_extra_fields(client):
    # The typed models must read every result ever stored: one of the first version had a
    # four-field robustness block, no valve numbers and fewer geometry parameters. Fields it
    # lacks read as null; a field the models do not declare (one the computation gained before
    # its model did) passes through.
    from gripdb.models import DimensioningResult

    part_id = upload(client, stl_bytes(plate()), roughness_rz_um=2.0, mass_kg=3.0).json()["id"]
    job = wait_done(client, client.post("/v1/dimensionings", json=job_body(part_id, cup_counts=[3], diameters_mm=[40.0]),
                                        headers=WRITE).json()["id"])
    assert job["status"] == "succeeded"
    with client.app.state.session_factory() as session, session.begin():
        row = session.query(DimensioningResult).filter_by(dimensioning_id=job["id"]).one()
        result, provenance = json.loads(json.dumps(row.result)), json.loads(json.dumps(row.provenance))
        for entry in [result["best"], result["reference"]] + result["configurations"]:
            for key in ("ejector_model", "reachable_vacuum_mbar", "hysteresis_mbar", "pulses", "switching_frequency_hz",
                        "reevacuation_time_s", "evacuation_time_s", "unbalanced_moment_nmm"):
                entry.pop(key, None)
            entry["robustness"] = {k: entry["robustness"][k] for k in ("share", "feasible_share", "samples",
                                                                        "tolerance_mm")}
        result["configurations"][0]["hose_inner_diameter_mm"] = 4.0       # not declared (yet)
        result["per_year"] = {"air_consumption_m3": 12.5}
        del provenance["geometry_parameters"]["min_ring_area_mm2"]
        row.result, row.provenance = result, provenance
    for view in ("full", "summary"):
        resp = client.get(f"/v1/dimensionings/{job['id']}", params={"view": view})
        assert resp.status_code == 200, resp.text
        served = resp.json()["result"]
        assert served["best"]["ejector_model"] is None and served["best"]["robustness"]["holding_rule"] is None
        assert served["best"]["robustness"]["share"] == result["best"]["robustness"]["share"]
        assert served["configurations"][0]["hose_inner_diameter_mm"] == 4.0
        assert served["per_year"] == {"air_consumption_m3": 12.5}
        assert served["provenance"]["geometry_parameters"]["min_ring_area_mm2"] is None
        assert served["provenance"]["geometry_parameters"]["pitch_mm"] == provenance["geometry_parameters"]["pitch_mm"]
