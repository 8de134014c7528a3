"""Run benchmarks by name, each printing its table: ``python -m bench [NAME ...]``.

Names: ``grid``, ``curve_grid``, ``hoses``, ``holding``, ``calc_http``, ``geometry``, ``ga``, ``dimensioning``, ``csv_import``, ``limits``, ``page``; groups:
``pneumatics``
(grid + curve_grid + calc_http), ``all`` (everything, tens of minutes). Without a name:
``pneumatics``. Arguments after ``--`` go to each benchmark but ``dimensioning`` (e.g. ``-- --json``).
"""

from __future__ import annotations

import importlib
import sys

BENCHMARKS = ("grid", "curve_grid", "hoses", "holding", "calc_http", "geometry", "ga", "dimensioning", "csv_import", "limits", "page")
GROUPS = {"pneumatics": ("grid", "curve_grid", "calc_http"), "all": BENCHMARKS}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    names, rest = (argv[:argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (argv, [])
    chosen: list[str] = []
    for name in names or ["pneumatics"]:
        members = GROUPS.get(name, (name,))
        unknown = [m for m in members if m not in BENCHMARKS]
        if unknown:
            print(f"unknown benchmark {unknown[0]!r}; names: {', '.join(BENCHMARKS + tuple(GROUPS))}", file=sys.stderr)
            return 2
        chosen += [m for m in members if m not in chosen]
    for name in chosen:
        print(f"\n=== bench.bench_{name} ===", flush=True)
        module = importlib.import_module(f"bench.bench_{name}")
        # bench_dimensioning takes no arguments; the others parse theirs (none: defaults)
        module.main() if name == "dimensioning" else module.main(rest)
    return 0


if __name__ == "__main__":
    sys.exit(main())
