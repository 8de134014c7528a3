"""The ``gripdb`` command line on a fresh SQLite data directory."""

from __future__ import annotations

import os
import subprocess
import sys


def run(args, data_dir, **kw):
    env = {k: v for k, v in os.environ.items() if not k.startswith("GRIPDB_")} | {"GRIPDB_DATA_DIR": str(data_dir)}
    return subprocess.run([sys.executable, "-m", "gripdb.cli", *args], env=env, capture_output=True, text=True,
                          timeout=120, **kw)


def test_upgrade_load_export_import(tmp_path):
    data = tmp_path / "data"
    assert run(["db", "upgrade"], data).returncode == 0
    loaded = run(["data", "load-defaults"], data)
    assert loaded.returncode == 0, loaded.stderr
    assert run(["data", "load-defaults"], data).returncode == 1  # not on a non-empty catalogue
    out = run(["data", "export", "ejectors"], data)
    assert out.returncode == 0 and out.stdout.count("\n") == 4 and "compact-1.5" in out.stdout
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


def test_a_cr_inside_a_text_survives_export_and_import(tmp_path):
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


def test_dimension_and_recalculate_from_the_command_line(tmp_path):
    import json

    from tests.meshes import plate, stl_bytes

    data = tmp_path / "data"
    part = tmp_path / "plate.stl"
    part.write_bytes(stl_bytes(plate()))
    out = run(["dimension", str(part), "--cup-counts", "3", "--diameters-mm", "40", "--target-mbar", "300:800:50",
               "--minimum-mbar", "100:750:50", "--process-time-s", "5", "--variants", "1", "--json",
               "--parallel", "1"], data)
    assert out.returncode == 0, out.stderr[-2000:]
    job = json.loads(out.stdout)
    assert job["status"] == "succeeded" and job["result"]["best"]["diameter_mm"] == 40.0
    assert "configurations" in out.stderr  # the progress bar
    nothing = run(["recalculate", "--stale"], data)
    assert nothing.returncode == 0 and "nothing to recalculate" in nothing.stdout
    # change the leakage rows of SAB 40 through a CSV import: the result becomes stale
    leak_csv = tmp_path / "leak.csv"
    leak_csv.write_text("gripper,rz_min_um,rz_max_um,leak_rate_mbar_s,reference_volume_cm3,source\n"
                        "SAB 40,0,4,13.0,85,lab\n")
    assert run(["data", "import", "leakage-rates", str(leak_csv)], data).returncode == 0
    redone = run(["recalculate", "--stale", "--parallel", "1"], data)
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


def test_data_command_errors_are_one_line_and_exit_2(tmp_path):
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


def test_replace_import_with_cascade_and_a_stale_export_from_the_command_line(tmp_path):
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
