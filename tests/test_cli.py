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
