"""The ``gripdb`` command line on a fresh SQLite data directory.

The data and database commands run in this process through ``service.cli.main``, the function
the console script calls, with the environment a fresh process gets (no ``GRIPDB_*`` but the data
directory): a new interpreter importing the stack costs 2–4 s a command on a loaded 2-core
machine, and these tests run thirty commands. The commands that run jobs (``dimension``,
``recalculate``), whose Dask workers are processes of their own, and one data command of
:func:`test_upgrade_load_export_import` run as ``python -m service.cli`` processes.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


def run_process(args, data_dir):
    """``python -m service.cli *args`` in a process of its own, with no ``GRIPDB_*`` setting of the
    caller's but the data directory."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("GRIPDB_")} | {"GRIPDB_DATA_DIR": str(data_dir)}
    return subprocess.run([sys.executable, "-m", "service.cli", *args], env=env, capture_output=True, text=True,
                          timeout=120)


@pytest.fixture
def run(monkeypatch, capsys):
    """``run(args, data_dir)``: a data or database command run by ``service.cli.main`` in this
    process with the environment :func:`run_process` gives, as a ``CompletedProcess`` (exit status,
    stdout, stderr); an exception the command lets out fails the test as a traceback would."""
    from gripdb.settings import get_settings
    from service.cli import main

    def run_in_process(args, data_dir):
        for key in [k for k in os.environ if k.startswith("GRIPDB_")]:
            monkeypatch.delenv(key)
        monkeypatch.setenv("GRIPDB_DATA_DIR", str(data_dir))
        get_settings.cache_clear()            # the settings are read once per process
        capsys.readouterr()
        try:
            status = main(list(map(str, args)))
        except SystemExit as exc:             # argparse's usage errors
            status = exc.code
        finally:
            get_settings.cache_clear()
        out = capsys.readouterr()
        return subprocess.CompletedProcess(args, status, out.out, out.err)

    yield run_in_process
    get_settings.cache_clear()                # before monkeypatch gives the environment back


def test_upgrade_load_export_import(tmp_path, run):
    data = tmp_path / "data"
    assert run(["db", "upgrade"], data).returncode == 0
    loaded = run(["data", "load-defaults"], data)
    assert loaded.returncode == 0, loaded.stderr
    assert run(["data", "load-defaults"], data).returncode == 1  # not on a non-empty catalogue
    out = run_process(["data", "export", "ejectors"], data)       # the console entry, end to end
    # the header and the four default ejectors
    assert out.returncode == 0 and out.stdout.count("\n") == 5 and "compact-1.5-curve" in out.stdout
    points = run_process(["data", "export", "ejector-curve-points"], data)
    assert points.returncode == 0 and points.stdout.count("\n") == 1 + 9, points.stderr
    csv_file = tmp_path / "ej.csv"
    csv_file.write_text("name,suction_flow_l_min,air_consumption_l_min,max_vacuum_mbar\nbig,200,300,900\n")
    imported = run(["data", "import", "ejectors", str(csv_file)], data)
    assert imported.returncode == 0, imported.stderr
    assert "big" in run(["data", "export", "ejectors"], data).stdout
    csv_file.write_text("name,suction_flow_l_min,air_consumption_l_min,max_vacuum_mbar\nbad,-1,300,900\n")
    failed = run(["data", "import", "ejectors", str(csv_file)], data)
    assert failed.returncode == 2 and "row 2" in failed.stderr
    assert "must be at least 0.001" in failed.stderr and "Input should" not in failed.stderr, failed.stderr
    assert "bad" not in run(["data", "export", "ejectors"], data).stdout
    assert (data / "gripdb.sqlite3").exists()


def test_a_cr_inside_a_text_survives_export_and_import(tmp_path, run):
    # The file was read with universal newlines: a CR quoted inside a description came back as LF.
    data = tmp_path / "data"
    assert run(["db", "upgrade"], data).returncode == 0
    source = tmp_path / "sc.csv"
    source.write_bytes(b'name,description\r\ncr_text,"line 1\rline 2"\r\n')
    assert run(["data", "import", "surface-classes", str(source)], data).returncode == 0
    exported = tmp_path / "out.csv"
    assert run(["data", "export", "surface-classes", str(exported)], data).returncode == 0
    assert b'"line 1\rline 2"' in exported.read_bytes()
    again = run(["data", "import", "surface-classes", str(exported)], data)
    assert again.returncode == 0, again.stderr
    assert "'created': 0, 'updated': 0, 'unchanged': 1" in again.stdout, again.stdout


def test_dimension_and_recalculate_from_the_command_line(tmp_path, run):
    import json

    from tests.meshes import plate, stl_bytes

    data = tmp_path / "data"
    part = tmp_path / "plate.stl"
    part.write_bytes(stl_bytes(plate()))
    out = run_process(["dimension", str(part), "--cup-counts", "3", "--diameters-mm", "40", "--target-mbar", "300:800:50",
               "--minimum-mbar", "100:750:50", "--process-time-s", "5", "--variants", "1", "--json",
               "--parallel", "1", "--min-robustness", "0.9", "--roughness-rz-um", "2"], data)
    assert out.returncode == 0, out.stderr[-2000:]
    job = json.loads(out.stdout)
    assert job["status"] == "succeeded" and job["result"]["best"]["diameter_mm"] == 40.0
    assert job["provenance"]["parameters"]["min_robustness"] == 0.9
    assert job["result"]["best"]["robustness"]["min_robustness"] == 0.9
    assert "configurations" in out.stderr  # the progress bar
    nothing = run(["recalculate", "--stale"], data)            # runs no job: no Dask worker
    assert nothing.returncode == 0 and "nothing to recalculate" in nothing.stdout
    # change the leakage rows of SAB 40 through a CSV import: the result becomes stale
    leak_csv = tmp_path / "leak.csv"
    leak_csv.write_text("gripper,rz_min_um,rz_max_um,leak_rate_mbar_s,reference_volume_cm3,source\n"
                        "SAB 40,0,4,13.0,85,lab\n")
    assert run(["data", "import", "leakage-rates", str(leak_csv)], data).returncode == 0
    redone = run_process(["recalculate", "--stale", "--parallel", "1"], data)
    assert redone.returncode == 0, redone.stderr[-2000:]
    assert "recalculated 1 job(s)" in redone.stdout and "1 succeeded" in redone.stdout
    assert "nothing to recalculate" in run(["recalculate", "--stale"], data).stdout


def test_embedded_default_creates_and_keeps_one_api_key(tmp_path, capsys):
    from gripdb.auth import ensure_api_keys, key_matches
    from gripdb.settings import Settings

    settings = Settings(data_dir=tmp_path / "d", api_keys="")
    first = ensure_api_keys(settings)
    assert "created a write API key in" in capsys.readouterr().out
    key_file = tmp_path / "d" / "api-key"
    assert key_file.read_text().strip() == first[0] and len(first[0]) >= 32
    assert oct(key_file.stat().st_mode & 0o777) == "0o600"
    assert ensure_api_keys(settings) == first  # a restart keeps the key
    assert key_matches(first[0], first) and not key_matches(first[0] + "x", first)
    configured = Settings(data_dir=tmp_path / "e", api_keys="k" * 20 + "," + "m" * 20)
    assert ensure_api_keys(configured) == ["k" * 20, "m" * 20]


def test_placeholder_keys_are_refused():
    import pytest
    from pydantic import ValidationError

    from gripdb.settings import Settings

    with pytest.raises(ValidationError):
        Settings(api_keys="changeme")


def test_data_command_errors_are_one_line_and_exit_2(tmp_path, run):
    # `data export foo` ended in a traceback of gripdb.errors.NotFound (exit 1); so did an
    # unknown table or a missing file in `data import`.
    data = tmp_path / "data"
    assert run(["db", "upgrade"], data).returncode == 0
    ej = tmp_path / "ej.csv"
    ej.write_text("name,suction_flow_l_min,air_consumption_l_min,max_vacuum_mbar\nbig,200,300,900\n")
    for args, says in ((["data", "export", "foo"], "unknown table 'foo'; known: grippers"),
                       (["data", "export", "foo", str(tmp_path / "out.csv")], "unknown table 'foo'"),
                       (["data", "import", "foo", str(ej)], "import failed, nothing changed: unknown table 'foo'"),
                       (["data", "import", "ejectors", str(tmp_path / "missing.csv")], "cannot read"),
                       (["data", "import", "ejectors", str(ej), "--cascade"], "--cascade applies to mode 'replace'")):
        out = run(args, data)
        assert out.returncode == 2, (args, out.stderr)
        assert out.stderr.startswith("gripdb: ") and out.stderr.count("\n") == 1, (args, out.stderr)
        assert says in out.stderr and "Traceback" not in out.stderr, (args, out.stderr)
    assert not (tmp_path / "out.csv").exists()


def test_replace_import_with_cascade_and_a_stale_export_from_the_command_line(tmp_path, run):
    data = tmp_path / "data"
    assert run(["data", "load-defaults"], data).returncode == 0
    export = run(["data", "export", "grippers"], data).stdout
    two = tmp_path / "gr.csv"
    two.write_text("".join(line for line in export.splitlines(keepends=True) if "SAB 5" not in line
                           and "SAB 6" not in line), newline="")
    refused = run(["data", "import", "grippers", str(two), "--mode", "replace"], data)
    assert refused.returncode == 2 and "pass --cascade;" in refused.stderr, refused.stderr
    assert run(["data", "export", "grippers"], data).stdout == export
    done = run(["data", "import", "grippers", str(two), "--mode", "replace", "--cascade"], data)
    assert done.returncode == 0 and "'deleted': 2" in done.stdout, done.stderr
    assert [line.split(",")[2] for line in run(["data", "export", "grippers"], data).stdout.splitlines()[1:]] == \
        ["SAB 30", "SAB 40"]
    assert run(["data", "export", "holding-factors"], data).stdout.count("\n") == 1 + 12
    # an edit made from the old export after the row changed is refused (412 in HTTP)
    changed = tmp_path / "changed.csv"
    changed.write_text(two.read_text().replace(",4.4,", ",4.6,"), newline="")
    edited = run(["data", "import", "grippers", str(changed)], data)
    assert edited.returncode == 0 and "'updated': 1" in edited.stdout, edited.stderr     # SAB 40 now v2
    stale = tmp_path / "stale.csv"
    stale.write_text(two.read_text().replace(",1.9,", ",2.0,").replace(",4.4,", ",4.5,"), newline="")
    failed = run(["data", "import", "grippers", str(stale)], data)
    assert failed.returncode == 2 and "CSV row 3, column 'version'" in failed.stderr, failed.stderr
    assert "at version 2, not 1" in failed.stderr
    assert ",1.9," in run(["data", "export", "grippers"], data).stdout     # SAB 30's edit was not kept either


def test_serve_preparation_skips_an_example_part_over_the_face_limit(tmp_path, capsys):
    # GRIPDB_MAX_MESH_FACES below the example door's face count made `gripdb serve` die with a
    # traceback while seeding; the limit stands, the example is skipped with a warning.
    from sqlalchemy import create_engine, func, select

    from gripdb.commands import prepare_database
    from gripdb.models import Ejector, Part
    from gripdb.settings import Settings

    settings = Settings(data_dir=tmp_path / "data", max_mesh_faces=1000)
    settings.data_dir.mkdir()                   # as `gripdb serve` does before preparing
    prepare_database(settings)
    err = capsys.readouterr().err
    assert "warning: the example part was not loaded" in err and "1000" in err, err
    engine = create_engine(settings.resolved_database_url)
    with engine.connect() as conn:
        assert conn.execute(select(func.count()).select_from(Part)).scalar_one() == 0
        # the data set loaded: three constant ejectors and compact-1.5-curve
        assert conn.execute(select(func.count()).select_from(Ejector)).scalar_one() == 4
    engine.dispose()
    prepare_database(settings.model_copy(update={"max_mesh_faces": 4_000_000}))   # a later start with room
    engine = create_engine(settings.resolved_database_url)
    with engine.connect() as conn:
        assert conn.execute(select(func.count()).select_from(Part)).scalar_one() == 1
    engine.dispose()


def test_command_line_runs_leave_other_queued_jobs_to_their_process(tmp_path):
    # `gripdb dimension` / `recalculate` started a job engine that resumed every queued or
    # running job in the database: on a live server's database, each such job got a second
    # coordinator computing it again and racing the server to store the result.
    import json

    from gripdb.db import make_engine, make_session_factory
    from gripdb.jobs import service
    from gripdb.jobs.schemas import DimensioningRequest
    from gripdb.settings import Settings
    from tests.meshes import plate, stl_bytes

    data = tmp_path / "data"
    part = tmp_path / "plate.stl"
    part.write_bytes(stl_bytes(plate()))
    small = ["--cup-counts", "3", "--diameters-mm", "40", "--target-mbar", "300:800:100", "--minimum-mbar",
             "100:700:100", "--variants", "1", "--parallel", "1", "--json", "--roughness-rz-um", "2"]
    first = run_process(["dimension", str(part), *small], data)
    assert first.returncode == 0, first.stderr[-2000:]
    assert json.loads(first.stdout)["status"] == "succeeded"
    engine = make_engine(Settings(data_dir=data).resolved_database_url)
    factory = make_session_factory(engine)
    with factory() as session, session.begin():
        from gripdb.models import Part

        part_id = session.query(Part.id).filter(Part.name == "plate.stl").scalar()
        request = DimensioningRequest.model_validate({
            "part_id": part_id, "cup_counts": [3], "diameters_mm": [40], "segmentation_variants": 1,
            "reference": {"cup_count": 3, "diameter_mm": 40, "target_mbar": 600},
            "pressure_grid": {"target_mbar": {"start": 300, "stop": 800, "step": 100},
                              "minimum_mbar": {"start": 100, "stop": 700, "step": 100}}})
        queued, _ = service.create_job(session, request, "a server's job")   # as the API queues it
        queued_id = queued.id

    def status():
        with factory() as session:
            job = service.get_job(session, queued_id)
            return job.status, job.progress_done

    plate_b = tmp_path / "plate_b.stl"
    plate_b.write_bytes(stl_bytes(plate(width_mm=420.0)))
    assert run_process(["dimension", str(plate_b), *small], data).returncode == 0
    assert status() == ("queued", 0)
    left = run_process(["recalculate", "--all", "--parallel", "1"], data)
    assert left.returncode == 0, left.stderr[-2000:]
    assert "recalculated 2 job(s)" in left.stdout and "left to the process running them" in left.stderr
    assert queued_id in left.stderr and status() == ("queued", 0)
    resumed = run_process(["recalculate", "--stale", "--resume", "--parallel", "1"], data)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "recalculated 1 job(s)" in resumed.stdout and status()[0] == "succeeded"
    engine.dispose()


# --- gripdb dimension: the request's options, exit statuses, errors, the summary (issue 16, item 4) ------

def _parts_and_jobs(data):
    """(number of parts, number of jobs) stored in the data directory's database."""
    from sqlalchemy import create_engine, func, select

    from gripdb.models import Dimensioning, Part
    from gripdb.settings import Settings

    engine = create_engine(Settings(data_dir=data).resolved_database_url)
    try:
        with engine.connect() as conn:
            return (conn.execute(select(func.count()).select_from(Part)).scalar_one(),
                    conn.execute(select(func.count()).select_from(Dimensioning)).scalar_one())
    finally:
        engine.dispose()


def _request_leaves():
    """Every field path of the dimensioning request's JSON schema, nested objects' fields as
    ``load.safety_factor``."""
    from gripdb.jobs.options import NESTED, _resolve
    from gripdb.jobs.schemas import DimensioningRequest

    schema = DimensioningRequest.model_json_schema()
    defs = schema["$defs"]
    leaves = []
    for name, prop in schema["properties"].items():
        prop = _resolve(prop, defs)
        if name in NESTED:
            leaves += [f"{name}.{sub}" for sub in prop["properties"]]
        else:
            leaves.append(name)
    return leaves


def test_every_field_of_the_request_is_an_option_of_dimension():
    # the CLI could not set the acceleration or the safety factor (a 2 kg part silently got
    # a = 25 m/s²): the options are now generated from the request's own schema
    from gripdb.jobs import options

    generated = {o.dotted for o in options.request_options()}
    for leaf in _request_leaves():
        assert leaf in generated or leaf in options.BY_HAND or leaf.split(".")[0] in options.BY_HAND, leaf
    assert options.unsupported_fields() == []
    flags = {o.dotted: o.flag for o in options.request_options()}
    assert flags["load.acceleration_m_s2"] == "--acceleration-m-s2" and flags["load.safety_factor"] == "--safety-factor"
    assert flags["load.friction_coefficient"] == "--friction" and flags["load.load_case"] == "--load-case"
    assert flags["hose_inner_diameters_mm"] == "--hose-inner-diameters-mm"
    assert flags["operation.cycles_per_hour"] == "--cycles-per-hour" and flags["geometry.pitch_mm"] == "--pitch-mm"


def _body(argv, part_id=1, stored=False):
    """The request ``gripdb dimension *argv`` would send, and its validation by the API's model."""
    from gripdb.cli import build_parser
    from gripdb.jobs import cli as jobs_cli
    from gripdb.jobs import options

    args = build_parser().parse_args(["dimension", *argv])
    return jobs_cli._request_body(args, options.request_options(), part_id, for_stored_part=stored)


def test_each_generated_option_has_the_api_bounds():
    # one value beyond each numeric bound of the schema is refused by the same model, in words,
    # naming the option: the command line cannot drift from the API
    from pydantic import ValidationError

    from gripdb.jobs import cli as jobs_cli
    from gripdb.jobs import options
    from gripdb.jobs.options import _resolve
    from gripdb.jobs.schemas import DimensioningRequest

    schema = DimensioningRequest.model_json_schema()
    defs = schema["$defs"]
    checked = 0
    for o in options.request_options():
        prop = _resolve(schema["properties"][o.path[0]], defs)
        if len(o.path) == 2:
            prop = _resolve(prop["properties"][o.path[1]], defs)
        bounds = prop.get("items", prop) if o.kind in ("numbers", "integers") else prop
        for key, beyond, words in (("minimum", -1, "must be at least"), ("exclusiveMinimum", 0, "must be greater than"),
                                   ("maximum", 1, "must be at most")):
            if key not in bounds or o.kind not in ("number", "integer", "numbers", "integers"):
                continue
            value = bounds[key] + beyond
            text = str(int(value)) if o.kind in ("integer", "integers") else repr(float(value))
            if o.length:
                text = ",".join([text] * o.length)
            argv = [f"{o.flag}={text}"] + (["--load-case", "I"] if o.dotted == "load.safety_factor" else [])
            body = _body(["part.stl", *argv])
            with pytest.raises(ValidationError) as caught:
                DimensioningRequest.model_validate(body)
            said = jobs_cli._validation_words(caught.value)
            mine = [part for part in said.split("; ") if part.startswith(o.flag + " ")]
            assert mine and words in mine[0], (o.flag, said)
            checked += 1
    assert checked > 40


def test_with_part_id_roughness_and_mass_are_the_jobs():
    body = _body(["--part-id", "1", "--roughness-rz-um", "5", "--mass-kg", "3", "--load", "--acceleration-m-s2", "2"],
                 stored=True)
    assert body["part_id"] == 1 and body["roughness_rz_um"] == 5.0
    assert body["load"] == {"mass_kg": 3.0, "acceleration_m_s2": 2.0}
    # with a file they are the part's (stored with it), not the request's
    body = _body(["part.stl", "--roughness-rz-um", "5", "--mass-kg", "3", "--load"])
    assert "roughness_rz_um" not in body and body["load"] == {}
    assert body["diameters_mm"] == [30.0, 40.0, 50.0] and body["cup_counts"] == [3, 4, 5]
    assert body["reference"] == {"cup_count": 3, "diameter_mm": 30.0, "target_mbar": 600.0}
    assert _body(["part.stl", "--gripper-ids", "2", "--reference", "4x#2@550"])["reference"] == \
        {"cup_count": 4, "gripper_id": 2, "target_mbar": 550.0}
    assert "diameters_mm" not in _body(["part.stl", "--gripper-ids", "2"])
    assert "reference" not in _body(["part.stl", "--load", "--reference", "none"])


def test_dimension_bad_input_is_one_line_exit_2_and_stores_nothing(tmp_path, run):
    # raw pydantic text, exit 1 on a malformed --reference, a traceback on a missing file
    from tests.meshes import plate, stl_bytes

    data = tmp_path / "data"
    part = tmp_path / "plate.stl"
    part.write_bytes(stl_bytes(plate()))
    assert run(["db", "upgrade"], data).returncode == 0
    p = str(part)
    cases = [
        ([p, "--load", "--load-case", "I", "--safety-factor", "0.5"], "--safety-factor 0.5: must be at least 1"),
        ([p, "--load", "--friction", "0"], "--friction 0.0: must be at least 0.01"),
        ([p, "--safety-factor", "abc"], "argument --safety-factor: expected a number, got 'abc'"),
        ([p, "--reference", "3y30"], "argument --reference: expected COUNTxDIAMETER@TARGET_MBAR"),
        ([p, "--cup-counts", "3,0"], "--cup-counts 0 (value 2): must be at least 1"),
        ([p, "--cup-counts", "3,3"], "--cup-counts"),
        ([p, "--hose-inner-diameters-mm", "0.2,6"], "--hose-inner-diameters-mm 0.2 (value 1): must be at least 0.5"),
        ([p, "--cycles-per-hour", "10", "--hours-per-year", "100", "--currency", "eur"],
         "--currency 'eur': must be three capital letters (an ISO 4217 code such as EUR)"),
        ([p, "--hours-per-year", "100"], "--cycles-per-hour: is required"),
        ([p, "--target-mbar", "300:200:10"], "--target-mbar: stop (200.0) must not be below start (300.0)"),
        ([p, "--diameters-mm", "35", "--roughness-rz-um", "2"], "no gripper of diameter 35.0 mm; the table has [30.0, 40.0, 50.0, 60.0] "
                                      "(--diameters-mm)"),
        ([p, "--load", "--roughness-rz-um", "2"], "load mode needs load.mass_kg or the part's mass_kg (--mass-kg)"),
        ([p], "the part has no roughness_rz_um and the request gives none; the leakage table is keyed by roughness "
              "(--roughness-rz-um)"),
        ([p, "--load", "--reference", "none", "--mass-kg", "2", "--acceleration-m-s2", "-9.81", "--roughness-rz-um",
          "2"], "the acceleration cancels gravity"),
        ([p, "--report", str(tmp_path / "r.pdf")], "must end in .png or .svg"),
        ([p, "--part-id", "1"], "give a part file or --part-id (one of them)"),
        ([], "give a part file or --part-id"),
        (["--part-id", "1", "--units", "m"], "--units describes a file being stored"),
        (["--part-id", "99"], "part 99 does not exist (--part-id)"),
        (["--part-id", "1", "--mass-kg", "3"], "--mass-kg with --part-id is the load's mass: it needs load mode"),
        ([str(tmp_path / "missing.stl")], "no such file"),
    ]
    for args, says in cases:
        out = run(["dimension", *args], data)
        assert out.returncode == 2, (args, out.stdout, out.stderr)
        assert out.stderr.startswith("gripdb: ") and out.stderr.count("\n") == 1, (args, out.stderr)
        assert says in out.stderr, (args, out.stderr)
        for raw in ("Traceback", "Input should", "validation error", "pydantic", "type="):
            assert raw not in out.stderr, (args, out.stderr)
    assert _parts_and_jobs(data) == (1, 0)      # the seeded example part; nothing stored by a refused run


def test_a_reuploaded_part_follows_the_api_conflict_rule(tmp_path, run):
    # `gripdb dimension` reused a stored part when the same file came again and ignored the new
    # --units, --roughness-rz-um and --mass-kg (the run used the wrong leakage row); POST /v1/parts
    # answers 409. Both now go through gripdb.parts.service.upload_part.
    from gripdb.db import make_engine, make_session_factory
    from gripdb.parts import service as parts
    from gripdb.settings import Settings
    from tests.meshes import plate, stl_bytes

    data = tmp_path / "data"
    assert run(["db", "upgrade"], data).returncode == 0
    part = tmp_path / "plate.stl"
    part.write_bytes(stl_bytes(plate()))
    engine = make_engine(Settings(data_dir=data).resolved_database_url)
    with make_session_factory(engine)() as session, session.begin():
        stored, created = parts.upload_part(session, data=part.read_bytes(), file_type="stl", name="plate.stl",
                                            units="mm", roughness_rz_um=2.0, mass_kg=3.0, in_subprocess=False)
        assert created
        stored_id = stored.id
    engine.dispose()
    for args, said in ((["--units", "m"], "--units 'm' (stored: 'mm')"),
                       (["--roughness-rz-um", "5"], "--roughness-rz-um 5.0 (stored: 2.0)"),
                       (["--mass-kg", "4", "--units", "in"], "--units 'in' (stored: 'mm'), --mass-kg 4.0 (stored: 3.0)")):
        out = run(["dimension", str(part), *args], data)
        assert out.returncode == 2, out.stderr
        assert out.stderr.count("\n") == 1 and f"plate.stl is stored as part {stored_id} with other values" in out.stderr
        assert said in out.stderr and f"--part-id {stored_id}" in out.stderr, out.stderr
    assert _parts_and_jobs(data) == (1, 0)
    # the values as stored are no conflict (the run is refused later, for another reason: exit 2 too)
    same = run(["dimension", str(part), "--units", "mm", "--roughness-rz-um", "2", "--diameters-mm", "35"], data)
    assert same.returncode == 2 and "no gripper of diameter 35.0 mm" in same.stderr, same.stderr


def test_data_commands_on_an_unmigrated_directory_say_so_in_one_line(tmp_path, run):
    # `gripdb data export ejectors` on an empty data directory printed a traceback (no such table)
    data = tmp_path / "empty"
    csv_file = tmp_path / "ej.csv"
    csv_file.write_text("name,suction_flow_l_min,air_consumption_l_min,max_vacuum_mbar\nbig,200,300,900\n")
    for args in (["data", "export", "ejectors"], ["data", "import", "ejectors", str(csv_file)]):
        out = run(args, data)
        assert out.returncode == 2, (args, out.stderr)
        assert out.stderr.count("\n") == 1 and "has no gripdb tables yet: run `gripdb db upgrade`" in out.stderr
        assert "Traceback" not in out.stderr and out.stdout == ""


def test_an_unexpected_error_is_one_line_exit_3(capsys, monkeypatch):
    from gripdb.cli import main

    def register(sub):
        def boom(args):
            raise RuntimeError("disk on fire\nsecond line")
        sub.add_parser("boom").set_defaults(func=boom)

    monkeypatch.delenv("GRIPDB_DEBUG", raising=False)
    assert main(["boom"], extra_commands=[register]) == 3
    err = capsys.readouterr().err
    assert err == "gripdb: failed: RuntimeError: disk on fire (GRIPDB_DEBUG=1 shows the traceback)\n"
    monkeypatch.setenv("GRIPDB_DEBUG", "1")
    with pytest.raises(RuntimeError):
        main(["boom"], extra_commands=[register])


def test_dimension_help_lists_the_load_options_and_the_exit_statuses(run, tmp_path):
    out = run(["dimension", "--help"], tmp_path / "data")
    assert out.returncode == 0
    text = " ".join(out.stdout.split())
    for flag in ("--acceleration-m-s2", "--safety-factor", "--friction", "--load-case", "--safety-falling-off",
                 "--hose-inner-diameters-mm", "--cycles-per-hour", "--price-per-kwh", "--part-id", "--report",
                 "--layout"):
        assert flag in text, flag
    assert "along gravity; 25 m/s² = emergency stop (Seegräber); ≥ -1000, ≤ 1000; default 25" in text
    for status in ("0 a feasible answer", "1 the job ran and no configuration is feasible", "2 bad input",
                   "3 the computation failed"):
        assert status in text, status


def test_dimension_summary_exit_0_and_exit_1(tmp_path):
    # exit 0 when feasible, 1 when the job ran and nothing is feasible (it was 0); the summary
    # states F_req and what it assumed, the gripper's name, the robustness and the files
    import json
    import math

    from sqlalchemy import create_engine, select

    from gripdb.models import Dimensioning
    from gripdb.settings import Settings
    from tests.meshes import plate, stl_bytes

    data = tmp_path / "data"
    part = tmp_path / "plate.stl"
    part.write_bytes(stl_bytes(plate()))
    quick = ["--cup-counts", "3", "--diameters-mm", "40", "--target-mbar", "300:800:50", "--minimum-mbar",
             "100:750:50", "--variants", "1", "--parallel", "1", "--reference", "none", "--load"]
    report, layout = tmp_path / "report.png", tmp_path / "layout.stl"
    # min_robustness 0: three cups on one line (the plate's layout) perturbed into thin triangles
    # need thousands of mbar in 95 % of the samples (docs/model.md §6.9)
    ok = run_process(["dimension", str(part), *quick, "--min-robustness", "0", "--roughness-rz-um", "2", "--mass-kg", "2",
                      "--load-case", "II",
                      "--acceleration-m-s2", "5", "--safety-factor", "2", "--friction", "0.4",
                      "--hose-inner-diameters-mm", "4,6", "--cycles-per-hour", "600", "--hours-per-year", "4000",
                      "--report", str(report), "--layout", str(layout)], data)
    assert ok.returncode == 0, ok.stderr[-2000:]
    # load case II: F = m·(g + a/μ)·S = 2 kg · (9.81 + 5/0.4) m/s² · 2 = 89.24 N
    text = ok.stdout
    assert "required force: F_req = 89.2 N, load case II (cup horizontal, load horizontal)" in text, text
    assert ("assuming m = 2 kg, a = 5 m/s² along gravity, g = 9.81 m/s² (default), S = 2, μ = 0.4" in text), text
    assert "shared among the cups as by a rigid gripper body" in text and "(default)" in text
    assert "best: 3 × SAB 40 (d 40 mm, gripper id 2)" in text, text
    assert "robustness: holds in" in text and "placements perturbed by σ = 2 mm (asked: 0 %" in text
    assert "per year:" in text
    assert f"report written to {report}" in text and f"layout written to {layout}" in text
    assert "gripdb serve` runs on this database" in text
    assert report.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    stl = layout.read_bytes()
    assert len(stl) > 84 and (len(stl) - 84) % 50 == 0
    assert int.from_bytes(stl[80:84], "little") == (len(stl) - 84) // 50
    # what was asked reached the job as the API's request
    engine = create_engine(Settings(data_dir=data).resolved_database_url)
    with engine.connect() as conn:
        (request,) = conn.execute(select(Dimensioning.request)).scalars().all()
    engine.dispose()
    assert request["load"]["load_case"] == "II" and request["load"]["safety_factor"] == 2.0
    assert request["load"]["friction_coefficient"] == 0.4 and request["load"]["acceleration_m_s2"] == 5.0
    assert request["hose_inner_diameters_mm"] == [4.0, 6.0] and request["operation"]["cycles_per_hour"] == 600.0
    assert request.get("reference") is None

    # 1000 kg on three 40 mm cups: F = 1000 · (9.81 + 25) · 1.5 = 52215 N (load case I, defaults a and
    # S) would need about 1.4e5 mbar: nothing feasible, exit 1
    heavy = tmp_path / "heavy.stl"
    heavy.write_bytes(stl_bytes(plate(width_mm=410.0)))
    none = run_process(["dimension", str(heavy), *quick, "--roughness-rz-um", "2", "--mass-kg", "1000", "--load-case",
                        "I", "--report", str(tmp_path / "none.svg"), "--layout", str(tmp_path / "none.glb")], data)
    assert none.returncode == 1, none.stderr[-2000:]
    assert "F_req = 52215.0 N, load case I" in none.stdout, none.stdout
    assert "a = 25 m/s² along gravity (default: an emergency stop), g = 9.81 m/s² (default)" in none.stdout
    assert "S = 1.5 (default)" in none.stdout
    assert "no feasible configuration" in none.stdout
    # Δp_req = 52215 N / (3 · nGOI 1 · π·20² mm²) · 1e4 = 138 500 mbar (sum of a centred layout)
    # (the GA's layout is centred to within a few mm, which shifts the rigid shares by under 1 %)
    import re

    need = re.search(r"3 × SAB 40: needs Δp_min ≥ ([0-9.e+]+) mbar \(planned layout\)", none.stdout)
    assert need and float(need.group(1)) == pytest.approx(52215.0 / (3 * math.pi * 20.0 ** 2) * 1e4, rel=0.01), \
        none.stdout
    assert "the grid's Δp_min goes up to 750 mbar (--minimum-mbar)" in none.stdout
    assert "--layout not written" in none.stdout and "no feasible configuration" in none.stdout
    assert (tmp_path / "none.svg").read_text().lstrip().startswith("<?xml")
    assert not (tmp_path / "none.glb").exists()
    as_json = run_process(["dimension", str(heavy), *quick, "--mass-kg", "1000", "--load-case", "I", "--json"], data)
    assert as_json.returncode == 1 and json.loads(as_json.stdout)["result"]["best"] is None


def test_summary_of_a_reference_mode_answer_whose_reference_could_not_be_placed():
    # the answer computed from configurations built by hand (tests/test_job_compute.py):
    # F_req = 600 mbar · 3 · 0.9 · 300 mm² · 1e-4 = 48.6 N
    from gripdb.jobs import compute
    from gripdb.jobs.cli import summary_lines
    from tests.test_job_compute import EJECTOR, config, reference_request, unplaced_reference

    request = reference_request(250.0)
    result = compute.assemble(request, [EJECTOR], [config([(-100.0, 0.0), (100.0, 0.0)])], unplaced_reference(),
                              mass_kg=None)
    job = {"id": "j1", "status": "succeeded", "error": None, "request": request, "result": result,
           "provenance": {}}
    text = "\n".join(summary_lines(job, 1.0, names={7: "SAB 35", 9: "SAB 20"}, given=set(), part_mass_kg=None))
    assert ("required force: F_req = 48.6 N, what the reference design 3 × SAB 20 (d 20 mm) holds at Δp_ref = 600 mbar"
            in text), text
    assert "the reference could not be placed on this part" in text and "continuous suction only" in text
    assert "best: 2 × SAB 35 (d 35.7 mm, gripper id 7), ejector E" in text
    assert "vs reference" not in text and "less air than the reference" not in text
    assert "% less air than continuous suction" in text
    assert "robustness: not sampled (--robustness-samples 0)" in text
    assert "layout.glb|stl at /v1/dimensionings/j1/" in text


def test_summary_says_more_air_when_the_reference_uses_less_and_names_options_in_warnings():
    from gripdb.jobs.cli import in_option_words, summary_lines

    best = {"cup_count": 4, "gripper_id": 2, "diameter_mm": 40.0, "ejector_name": "E", "target_mbar": 800.0,
            "minimum_mbar": 750.0, "air_consumption_l": 0.292, "ejector_on_time_s": 0.389, "robustness": None}
    result = {"mode": "reference", "required_force_n": 353.4, "best": best,
              "reference": {"cup_count": 3, "gripper_id": 3, "diameter_mm": 50.0, "air_consumption_l": 0.168,
                            "ejector_on_time_s": 0.224},
              "reference_configurations": [{"gripper_id": 3, "diameter_mm": 50.0, "feasible": True}],
              "configurations": [], "savings": {"vs_reference_percent": -73.6, "vs_continuous_percent": 80.5},
              "warnings": ["raise pressure_grid.target_mbar.stop to see; min_robustness = 0.95 is not applied"]}
    job = {"id": "j2", "status": "succeeded", "error": None, "result": result, "provenance": {},
           "request": {"reference": {"cup_count": 3, "diameter_mm": 50.0, "target_mbar": 600.0}}}
    text = "\n".join(summary_lines(job, 1.0, names={2: "SAB 40", 3: "SAB 50"}, given=set(), part_mass_kg=None))
    assert "savings: 73.6 % more air than the reference, 80.5 % less air than continuous suction" in text, text
    assert "3 × SAB 50 (d 50 mm) holds at Δp_ref = 600 mbar" in text
    assert "warning: raise --target-mbar to see; --min-robustness = 0.95 is not applied" in text
    assert in_option_words("pressure_grid.minimum_mbar.start") == "--minimum-mbar"


def test_serve_caches_the_seeded_example_parts_geometry_once(tmp_path, monkeypatch):
    # `gripdb serve` on a new data directory computes the example part's default geometry while
    # seeding, so the configurator's first preview of it is a cache read (issue 17's ≤ 2 s); a
    # later start, with the part already there, computes nothing. uvicorn.run is replaced: the
    # preparation is what is tested, not the server.
    import argparse

    import uvicorn
    from sqlalchemy import create_engine, func, select

    from gripdb.db import make_session_factory
    from gripdb.models import GeometryCache, Part
    from gripdb.parts import geometry
    from gripdb.settings import get_settings
    from service.cli import cmd_serve

    served = []
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: served.append((app, kw)))
    monkeypatch.delenv("GRIPDB_DATABASE_URL", raising=False)
    monkeypatch.setenv("GRIPDB_DATA_DIR", str(tmp_path / "data"))      # restored after: cmd_serve sets it
    args = argparse.Namespace(data_dir=tmp_path / "data", host="127.0.0.1", port=0, log_level="warning")
    try:
        assert cmd_serve(args) == 0 and len(served) == 1
        settings = get_settings()
        engine = create_engine(settings.resolved_database_url)
        with make_session_factory(engine)() as session:
            part = session.execute(select(Part)).scalars().one()
            assert session.execute(select(func.count()).select_from(GeometryCache)).scalar_one() == 1
            # the cached row is the one the preview route asks for (no query parameters)
            assert geometry.cached_geometry_blob(session, part, geometry.params_for(part, {})) is not None
        assert cmd_serve(args) == 0 and len(served) == 2          # a second start: nothing new
        with make_session_factory(engine)() as session:
            assert session.execute(select(func.count()).select_from(GeometryCache)).scalar_one() == 1
        engine.dispose()
    finally:
        get_settings.cache_clear()
