"""``gripdb dimension`` and ``gripdb recalculate``: the job engine without a server."""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
from pathlib import Path

from gripdb.models.jobs import FINISHED, JobStatus


def _range(text: str) -> dict:
    try:
        start, stop, step = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected start:stop:step in mbar, got {text!r}") from None
    return {"start": start, "stop": stop, "step": step}


def _ints(text: str) -> list[int]:
    return [int(v) for v in text.split(",") if v.strip()]


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def register(sub) -> None:
    p = sub.add_parser("dimension", help="dimension a gripper for a part file, without a server")
    p.add_argument("part_file", type=Path)
    p.add_argument("--units", choices=["mm", "m", "in"], default="mm")
    p.add_argument("--roughness-rz-um", type=float, default=2.0)
    p.add_argument("--mass-kg", type=float, default=None)
    p.add_argument("--cup-counts", type=_ints, default=[3, 4, 5])
    p.add_argument("--diameters-mm", type=_floats, default=[30.0, 40.0, 50.0])
    p.add_argument("--reference", default="3x30@600",
                   help="reference design as COUNTxDIAMETER@TARGET_MBAR (default 3x30@600)")
    p.add_argument("--load-case", choices=["I", "II", "III"], default=None,
                   help="decide what must be held from mass and load case instead of the reference")
    p.add_argument("--target-mbar", type=_range, default=_range("300:800:10"))
    p.add_argument("--minimum-mbar", type=_range, default=_range("100:790:10"))
    p.add_argument("--process-time-s", type=float, default=2.0)
    p.add_argument("--variants", type=int, default=4)
    p.add_argument("--min-robustness", type=float, default=None,
                   help="share of the perturbed placements in which Δp_min must hold (default 0.95; "
                        "0 = the nominal layout only)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--parallel", type=int, default=None, help="Dask workers (default: cores)")
    p.add_argument("--json", action="store_true", help="print the whole job as JSON")
    p.add_argument("--data-dir", type=Path, default=None)
    p.set_defaults(func=cmd_dimension)

    p = sub.add_parser("recalculate", help="recompute stale (or all) dimensioning results; earlier ones stay")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--stale", action="store_const", dest="scope", const="stale")
    group.add_argument("--all", action="store_const", dest="scope", const="all")
    p.set_defaults(scope="stale")
    p.add_argument("--parallel", type=int, default=None, help="Dask workers (default: cores)")
    p.add_argument("--resume", action="store_true",
                   help="also run the jobs left queued or running in the database (by an interrupted run); "
                        "only when no server uses this database, which would be running them itself")
    p.add_argument("--data-dir", type=Path, default=None)
    p.set_defaults(func=cmd_recalculate)


def _parse_reference(text: str) -> dict:
    try:
        count, rest = text.lower().split("x")
        diameter, target = rest.split("@")
        return {"cup_count": int(count), "diameter_mm": float(diameter), "target_mbar": float(target)}
    except ValueError:
        raise SystemExit(f"gripdb: --reference must look like 3x30@600, not {text!r}") from None


async def _run_jobs(settings, factory, job_ids: list[str], parallel: int | None, *, label: str) -> None:
    """Run exactly ``job_ids`` to the end, with a progress bar; no other job of the database is
    touched (one queued or running may be a live server's)."""
    from tqdm import tqdm

    from gripdb.jobs import service
    from gripdb.jobs.engine import JobEngine

    engine = JobEngine(factory, address=settings.dask_address, n_workers=parallel or settings.dask_workers)
    await engine.start(resume=False)
    try:
        for job_id in job_ids:
            engine.submit(job_id)
        with tqdm(total=None, desc=label, unit="cfg", file=sys.stderr) as bar:
            while True:
                with factory() as session:
                    jobs = [service.get_job(session, j) for j in job_ids]
                total = sum(j.progress_total for j in jobs)
                done = sum(j.progress_done for j in jobs)
                if total:
                    bar.total = total
                bar.n = done
                bar.refresh()
                if all(j.status in FINISHED for j in jobs):
                    break
                await asyncio.sleep(0.2)
    finally:
        await engine.stop()


def cmd_dimension(args) -> int:
    from gripdb.commands import open_database, prepare_database, settings_for
    from gripdb.errors import GripdbError
    from gripdb.jobs import service
    from gripdb.jobs.schemas import DimensioningRequest
    from gripdb.parts import service as parts

    settings = settings_for(args)
    prepare_database(settings, quiet=True)
    engine, factory = open_database(settings)
    body = {"cup_counts": args.cup_counts, "diameters_mm": args.diameters_mm,
            "reference": _parse_reference(args.reference),
            "pressure_grid": {"target_mbar": args.target_mbar, "minimum_mbar": args.minimum_mbar},
            "process_time_s": args.process_time_s, "segmentation_variants": args.variants, "seed": args.seed}
    if args.min_robustness is not None:
        body["min_robustness"] = args.min_robustness
    if args.load_case:
        body["load"] = {"load_case": args.load_case, "mass_kg": args.mass_kg}
    try:
        with factory() as session, session.begin():
            part, _ = parts.create_part(session, data=args.part_file.read_bytes(),
                                        file_type=args.part_file.suffix.lstrip("."), name=args.part_file.name,
                                        units=args.units, roughness_rz_um=args.roughness_rz_um,
                                        mass_kg=args.mass_kg, max_faces=settings.max_mesh_faces)
            request = DimensioningRequest.model_validate(body | {"part_id": part.id})
            job, _ = service.create_job(session, request, None)
            job_id = job.id
    except GripdbError as exc:
        print(f"gripdb: {exc.detail}", file=sys.stderr)
        for err in exc.errors:
            print(f"  {err}", file=sys.stderr)
        return 2
    except Exception as exc:  # pydantic ValidationError and friends: the options were wrong
        print(f"gripdb: invalid options: {exc}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    asyncio.run(_run_jobs(settings, factory, [job_id], args.parallel, label="configurations"))
    with factory() as session:
        job = service.get_job(session, job_id)
        res = service.current_result(session, job)
        out = {"id": job.id, "status": job.status, "error": job.error,
               "result": res.result if res else None, "provenance": res.provenance if res else None}
    engine.dispose()
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        _print_summary(out, time.perf_counter() - started)
    return 0 if out["status"] == JobStatus.SUCCEEDED else 1


def _print_summary(job: dict, seconds: float) -> None:
    print(f"job {job['id']}: {job['status']} in {seconds:.1f} s")
    if job["status"] != JobStatus.SUCCEEDED:
        print(f"  error: {job['error']}")
        return
    best, ref, sav = job["result"]["best"], job["result"]["reference"], job["result"]["savings"]
    if best is None:
        print("  no feasible configuration:", "; ".join(job["result"]["warnings"]))
        return
    print(f"  best: {best['cup_count']} × d {best['diameter_mm']:g} mm, ejector {best['ejector_name']}, "
          f"Δp {best['target_mbar']:g} mbar, Δp_min {best['minimum_mbar']:g} mbar")
    print(f"        air {best['air_consumption_l']:.3f} l, ejector on {best['ejector_on_time_s']:.3f} s")
    robustness = best.get("robustness")
    if robustness and robustness.get("share") is not None:
        print(f"        holds in {100 * robustness['share']:.1f} % of {robustness['samples']} placements perturbed by "
              f"σ = {robustness['tolerance_mm']:g} mm (asked: {100 * robustness.get('min_robustness', 0.0):g} %)")
    if ref:
        print(f"  reference: {ref['cup_count']} × d {ref['diameter_mm']:g} mm: air {ref['air_consumption_l']:.3f} l, "
              f"on {ref['ejector_on_time_s']:.3f} s")
    if sav["vs_reference_percent"] is not None:
        print(f"  savings: {sav['vs_reference_percent']:.1f} % vs reference, "
              f"{sav['vs_continuous_percent']:.1f} % vs continuous suction")
    for warning in job["result"]["warnings"]:
        print(f"  warning: {warning}")
    if job["provenance"].get("illustrative_data"):
        print("  note: computed from the ILLUSTRATIVE default data set, not measurements")


def cmd_recalculate(args) -> int:
    from gripdb.commands import open_database, prepare_database, settings_for
    from gripdb.jobs import service
    from gripdb.jobs.recalc import start_recalculation

    settings = settings_for(args)
    prepare_database(settings, quiet=True)
    engine, factory = open_database(settings)
    with factory() as session, session.begin():
        elsewhere = service.unfinished_jobs(session)      # before this command queues any
        rec = start_recalculation(session, args.scope)
        job_ids = [j for j in rec.job_ids if j not in elsewhere]
    if args.resume:
        job_ids += elsewhere
    elif elsewhere:
        print(f"gripdb: {len(elsewhere)} job(s) already queued or running, left to the process running them "
              "(a server, or --resume after an interrupted run): " + ", ".join(elsewhere), file=sys.stderr)
    if not job_ids:
        print(f"gripdb: nothing to recalculate ({args.scope})")
        engine.dispose()
        return 0
    started = time.perf_counter()
    asyncio.run(_run_jobs(settings, factory, job_ids, args.parallel, label=f"recalculating {len(job_ids)} job(s)"))
    with factory() as session:
        statuses = [service.get_job(session, j).status for j in job_ids]
    engine.dispose()
    ok = statuses.count(JobStatus.SUCCEEDED)
    print(f"gripdb: recalculated {len(job_ids)} job(s) in {time.perf_counter() - started:.1f} s: "
          f"{ok} succeeded, {len(job_ids) - ok} failed; earlier results kept")
    return 0 if ok == len(job_ids) else 1
