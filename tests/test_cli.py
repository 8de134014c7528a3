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
               "--parallel", "1", "--min-robustness", "0.9"], data)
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
             "100:700:100", "--variants", "1", "--parallel", "1", "--json"]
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
