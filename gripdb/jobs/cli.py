"""``gripdb dimension`` and ``gripdb recalculate``: the job engine without a server.

``dimension`` is ``POST /v1/parts`` and ``POST /v1/dimensionings`` on the data directory's
database: the file stored by the API's upload rule (:func:`gripdb.parts.service.upload_part`), the
request's options generated from its model (:mod:`gripdb.jobs.options`) and validated by it, errors
as one line naming the options, and a summary of what was assumed and found; the exit status says
which (:data:`EXIT_STATUSES`)."""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
from pathlib import Path

from gripdb.commands import EXIT_BAD_INPUT, EXIT_FAULT
from gripdb.models.jobs import FINISHED, JobStatus


#: exit statuses of ``gripdb dimension`` (README § The command line; ``--help`` says them too)
EXIT_FEASIBLE = 0       # the job ran and found a feasible configuration
EXIT_NONE_FEASIBLE = 1  # the job ran; no configuration holds the part within the grid
# EXIT_BAD_INPUT (2): the options, the file or the data refuse the request, nothing stored;
# EXIT_FAULT (3): the computation failed (the job's error is printed), not the input's fault

EXIT_STATUSES = f"""exit status:
  {EXIT_FEASIBLE}  a feasible answer (the best configuration is printed)
  {EXIT_NONE_FEASIBLE}  the job ran and no configuration is feasible (the warnings say why)
  {EXIT_BAD_INPUT}  bad input: an option, the part file, a conflict with a stored part, or the data;
     one line on stderr, nothing computed
  {EXIT_FAULT}  the computation failed (a fault, not the input): the job's error is printed"""

#: the options the part takes on upload (``POST /v1/parts``'s form fields): with a file they are
#: stored with the part (the same file again with other values is refused, as the API's 409);
#: with ``--part-id`` roughness and mass are the request's for this job, the others are refused
PART_FIELDS = {"units": "--units", "roughness_rz_um": "--roughness-rz-um", "mass_kg": "--mass-kg",
               "center_of_mass_mm": "--center-of-mass-mm", "grip_side": "--grip-side"}
#: the request paths given by hand (gripdb.jobs.options.BY_HAND) and the options that give them
HAND_FLAGS = {"part_id": "--part-id", "reference": "--reference", "pressure_grid.target_mbar": "--target-mbar",
              "pressure_grid.minimum_mbar": "--minimum-mbar", "pressure_grid": "--target-mbar/--minimum-mbar",
              "roughness_rz_um": "--roughness-rz-um", "load.mass_kg": "--mass-kg", "load": "--load",
              "mass_kg": "--mass-kg", "units": "--units", "center_of_mass_mm": "--center-of-mass-mm",
              "grip_side": "--grip-side"}
DEFAULT_DIAMETERS_MM = [30.0, 40.0, 50.0]
DEFAULT_CUP_COUNTS = [3, 4, 5]
REPORT_SUFFIXES = (".png", ".svg")
LAYOUT_SUFFIXES = (".glb", ".stl")


def _range(text: str) -> dict:
    try:
        start, stop, step = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected start:stop:step in mbar, got {text!r}") from None
    return {"start": start, "stop": stop, "step": step}


def _point(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected x,y,z in mm, got {text!r}")
    return values


def _reference(text: str) -> dict | None:
    """``COUNTxDIAMETER@TARGET_MBAR`` (3x30@600), ``COUNTx#GRIPPER_ID@TARGET_MBAR`` (3x#2@600) or
    ``none``."""
    if text.strip().lower() == "none":
        return None
    try:
        count, rest = text.lower().split("x", 1)
        gripper, target = rest.split("@")
        spec: dict = {"cup_count": int(count), "target_mbar": float(target)}
        if gripper.startswith("#"):
            spec["gripper_id"] = int(gripper[1:])
        else:
            spec["diameter_mm"] = float(gripper)
        return spec
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected COUNTxDIAMETER@TARGET_MBAR (3x30@600), COUNTx#GRIPPER_ID@"
                                         f"TARGET_MBAR (3x#2@600) or none, got {text!r}") from None


def _file_with(suffixes: tuple[str, ...]):
    def parse(text: str) -> Path:
        path = Path(text)
        if path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text!r} must end in {' or '.join(suffixes)} (the format is "
                                             "taken from it)")
        return path
    return parse


def register(sub) -> None:
    from gripdb.jobs import options as request_options

    p = sub.add_parser(
        "dimension", help="dimension a gripper for a part file, without a server",
        description="Dimension a gripper for a part, as POST /v1/dimensionings does, and print the answer. "
                    "Every option of the request is here, with the API's bounds and defaults; options not "
                    "given keep the request's default.",
        epilog=EXIT_STATUSES, formatter_class=argparse.RawDescriptionHelpFormatter)
    part = p.add_argument_group("the part (an uploaded file's fields follow POST /v1/parts: the same file "
                                "again with other values is refused, exit 2)")
    part.add_argument("part_file", type=Path, nargs="?", help="STL, PLY, OBJ or STEP file (or give --part-id)")
    part.add_argument("--part-id", type=int, default=None, help="use the stored part of this id instead of a file")
    part.add_argument("--units", choices=["mm", "m", "in"], default=None, help="the file's units (default mm)")
    part.add_argument("--roughness-rz-um", type=float, default=None,
                      help="the part's roughness Rz, µm (keys the leakage table; stored with a new file, "
                           "for this job only with --part-id); default: the stored part's")
    part.add_argument("--mass-kg", type=float, default=None,
                      help="the part's mass, kg (load mode needs it; stored with a new file, for this job "
                           "only with --part-id); default: the stored part's")
    part.add_argument("--center-of-mass-mm", type=_point, default=None, metavar="X,Y,Z",
                      help="the part's centre of mass in the file's frame, mm (default: the mesh's)")
    cands = p.add_argument_group("candidates")
    cands.add_argument("--reference", type=_reference, default=_reference("3x30@600"),
                       help="reference design COUNTxDIAMETER@TARGET_MBAR or COUNTx#GRIPPER_ID@TARGET_MBAR, or "
                            "none in load mode (default 3x30@600)")
    load = p.add_argument_group(request_options.NESTED["load"][1])
    load.add_argument("--load", action="store_true",
                      help="decide what must be held from the part's mass and the load (the options below) "
                           "instead of the reference")
    grid = p.add_argument_group("pressure grid")
    grid.add_argument("--target-mbar", type=_range, default=None, metavar="START:STOP:STEP",
                      help="the Δp axis, mbar (default 300:800:10)")
    grid.add_argument("--minimum-mbar", type=_range, default=None, metavar="START:STOP:STEP",
                      help="the Δp_min axis, mbar (default 100:790:10)")
    groups = {"candidates": cands, request_options.NESTED["load"][1]: load}
    request_options.add_request_options(p, request_options.request_options(), groups, extra_help={
        "cup_counts": "default " + ",".join(map(str, DEFAULT_CUP_COUNTS)),
        "diameters_mm": "default " + ",".join(f"{d:g}" for d in DEFAULT_DIAMETERS_MM) + " unless --gripper-ids"})
    out = p.add_argument_group("running and output")
    out.add_argument("--parallel", type=int, default=None, help="Dask workers (default: cores)")
    out.add_argument("--json", action="store_true", help="print the whole job as JSON")
    out.add_argument("--report", type=_file_with(REPORT_SUFFIXES), default=None, metavar="FILE.png|svg",
                     help="write the report figure to FILE")
    out.add_argument("--layout", type=_file_with(LAYOUT_SUFFIXES), default=None, metavar="FILE.glb|stl",
                     help="write the best layout on the part (3D, for CAD) to FILE")
    out.add_argument("--data-dir", type=Path, default=None)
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


# --- what went wrong, in the command line's words ------------------------------------------------------

def _flag_map() -> dict[str, str]:
    from gripdb.jobs import options as request_options

    return HAND_FLAGS | {o.dotted: o.flag for o in request_options.request_options()}


def flag_for(field: str, flags: dict[str, str] | None = None) -> str | None:
    """The option that sets a request field (``load.safety_factor``, ``diameters_mm[0]``,
    ``pressure_grid.minimum_mbar.start``): the longest path of the map that is a prefix of it."""
    import re

    flags = _flag_map() if flags is None else flags
    parts = [p for p in re.split(r"[.\[\]]", field) if p and not p.isdigit()]
    for end in range(len(parts), 0, -1):
        found = flags.get(".".join(parts[:end]))
        if found:
            return found
    return None


def _validation_words(exc) -> str:
    """A pydantic ``ValidationError`` of the request as one line naming the options."""
    from gripdb.validation import error_fields, problem_in_words

    flags = _flag_map()
    said = []
    for err in exc.errors():
        loc = [str(p) for p in err.get("loc", ()) if isinstance(p, int) or str(p).isidentifier()]
        fields = error_fields(err)
        path = ".".join(p for p in loc if not p.isdigit())
        item = next((int(p) for p in loc if p.isdigit()), None)
        if fields:                                    # a cross-field rule: the first field is the one to change
            flag = flag_for(f"{path}.{fields[0]}" if path else fields[0], flags)
        else:
            flag = flag_for(path, flags)
        where = flag or path or "the request"
        value = "" if fields or err.get("type") == "missing" or isinstance(err.get("input"), dict) else \
            f" {err.get('input')!r}"
        if item is not None:
            value += f" (value {item + 1})"
        said.append(f"{where}{value}: {problem_in_words(err)}")
    return "; ".join(dict.fromkeys(said))


def _domain_words(exc) -> str:
    """A domain error (422/404/409 in the API) as one line, naming the options of its fields."""
    flags = _flag_map()
    named = [flag_for(str(e.get("field", "")), flags) for e in exc.errors if e.get("field")]
    named = list(dict.fromkeys(f for f in named if f))
    return exc.detail + (f" ({', '.join(named)})" if named else "")


def _conflict_words(exc, part_file: Path) -> str:
    """The API's 409 for the same bytes with other part values, as the command line says it."""
    part_id = next((e["part_id"] for e in exc.errors if "part_id" in e), "?")
    differ = ", ".join(f"{PART_FIELDS.get(e['field'], e['field'])} {e.get('value')!r} (stored: {e.get('stored')!r})"
                       for e in exc.errors)
    return (f"{part_file.name} is stored as part {part_id} with other values: {differ}; the stored part is kept "
            f"unchanged. Leave those options out to use it as stored, or give --part-id {part_id} (then "
            "--roughness-rz-um and --mass-kg apply to this job only)")


def _fail(message: str) -> int:
    from gripdb.commands import print_error

    print_error(message)
    return EXIT_BAD_INPUT


# --- the request ------------------------------------------------------------------------------------------

def _request_body(args, options, part_id: int, *, for_stored_part: bool) -> dict:
    """The request as POST /v1/dimensionings would get it, from the options given."""
    from gripdb.jobs import options as request_options

    given = request_options.given(args, options)
    body: dict = {"part_id": part_id, "reference": args.reference}
    if args.target_mbar or args.minimum_mbar:
        body["pressure_grid"] = {k: v for k, v in (("target_mbar", args.target_mbar),
                                                   ("minimum_mbar", args.minimum_mbar)) if v is not None}
    for path, value in given.items():
        request_options.set_path(body, path, value)
    if ("gripper_ids",) not in given and ("diameters_mm",) not in given:
        body["diameters_mm"] = DEFAULT_DIAMETERS_MM
    body.setdefault("cup_counts", DEFAULT_CUP_COUNTS)
    if args.load or "load" in body:
        load = body.setdefault("load", {})
        if for_stored_part and args.mass_kg is not None:
            load["mass_kg"] = args.mass_kg
    if for_stored_part and args.roughness_rz_um is not None:
        body["roughness_rz_um"] = args.roughness_rz_um
    if body["reference"] is None:
        del body["reference"]
    return body


def _store_part(session, args, settings):
    """(part id, the upload's note, whether it was stored now): the file stored by the API's rule
    (gripdb.parts.service.upload_part)."""
    from gripdb.parts import service as parts

    data = args.part_file.read_bytes()
    part, created = parts.upload_part(
        session, data=data, file_type=args.part_file.suffix.lstrip("."), name=args.part_file.name, units=args.units,
        roughness_rz_um=args.roughness_rz_um, mass_kg=args.mass_kg, center_of_mass_mm=args.center_of_mass_mm,
        max_faces=settings.max_mesh_faces)
    note = f"part {part.id}: {'stored' if created else 'the same file as stored before, used as stored'}"
    return part.id, note, created


def _take_back(factory, part_ids: list[int]) -> None:
    """Delete the parts a refused run stored: bad input changes nothing. The transaction that
    stored them was rolled back, but on SQLite the upload's savepoint (pysqlite starts no
    transaction before it) commits the part on its own."""
    from gripdb.models import Part
    from gripdb.parts import service as parts

    for part_id in part_ids:
        with factory() as session, session.begin():
            part = session.get(Part, part_id)
            if part is not None:
                parts.delete_part(session, part)


def cmd_dimension(args) -> int:
    from pydantic import ValidationError

    from gripdb.commands import open_database, prepare_database, settings_for
    from gripdb.errors import Conflict, GripdbError
    from gripdb.jobs import options as request_options
    from gripdb.jobs import service
    from gripdb.jobs.schemas import DimensioningRequest

    if (args.part_file is None) == (args.part_id is None):
        return _fail("give a part file or --part-id (one of them)")
    options = request_options.request_options()
    if args.part_id is not None:
        refused = [flag for flag, value in (("--units", args.units), ("--center-of-mass-mm", args.center_of_mass_mm))
                   if value is not None]
        if refused:
            return _fail(f"{' and '.join(refused)} describe{'s' if len(refused) == 1 else ''} a file being stored; "
                         "with --part-id the stored part's are used (gripdb dimension FILE stores a file)")
        if args.mass_kg is not None and not (args.load or any(
                o.path[0] == "load" for o in options if getattr(args, o.dest) is not None)):
            return _fail("--mass-kg with --part-id is the load's mass: it needs load mode (--load or a load "
                         "option); the reference mode does not use it")
    elif not args.part_file.is_file():
        return _fail(f"no such file: {args.part_file}")
    settings = settings_for(args)
    prepare_database(settings, quiet=True)
    engine, factory = open_database(settings)
    upload_note = None
    stored: list[int] = []          # the part this run stored, to take back if the request is refused
    try:
        with factory() as session, session.begin():
            if args.part_id is not None:
                part_id = args.part_id
            else:
                part_id, upload_note, created = _store_part(session, args, settings)
                stored += [part_id] if created else []
            body = _request_body(args, options, part_id, for_stored_part=args.part_id is not None)
            request = DimensioningRequest.model_validate(body)
            job, _ = service.create_job(session, request, None)
            job_id = job.id
    except (ValidationError, GripdbError, OSError) as exc:
        _take_back(factory, stored)
        engine.dispose()
        if isinstance(exc, ValidationError):
            return _fail("invalid options: " + _validation_words(exc))
        if isinstance(exc, Conflict) and args.part_file is not None:
            return _fail(_conflict_words(exc, args.part_file))
        if isinstance(exc, GripdbError):
            return _fail(_domain_words(exc))
        return _fail(f"cannot read {args.part_file}: {exc.strerror or exc}")
    if upload_note:
        print(f"gripdb: {upload_note}", file=sys.stderr)
    started = time.perf_counter()
    asyncio.run(_run_jobs(settings, factory, [job_id], args.parallel, label="configurations"))
    seconds = time.perf_counter() - started
    try:
        with factory() as session:
            job = service.get_job(session, job_id)
            res = service.current_result(session, job)
            out = {"id": job.id, "status": job.status, "error": job.error, "request": job.request,
                   "result": res.result if res else None, "provenance": res.provenance if res else None}
            names = _gripper_names(session)
            part_mass = _part_mass(session, job.part_id)
            written = _write_files(session, args, job_id, out)
    finally:
        engine.dispose()
    if args.json:
        print(json.dumps({k: v for k, v in out.items() if k != "request"}, indent=2))
    else:
        given_paths = {".".join(p) for p in request_options.given(args, options)}
        if args.mass_kg is not None:
            given_paths.add("load.mass_kg")
        print("\n".join(summary_lines(out, seconds, names=names, given=given_paths, part_mass_kg=part_mass,
                                      settings=settings, written=written)))
    if out["status"] != JobStatus.SUCCEEDED:
        return EXIT_FAULT
    if written.get("error"):
        return EXIT_BAD_INPUT
    return EXIT_FEASIBLE if out["result"]["best"] is not None else EXIT_NONE_FEASIBLE


def _gripper_names(session) -> dict[int, str]:
    from sqlalchemy import select

    from gripdb.models import Gripper

    return dict(session.execute(select(Gripper.id, Gripper.name)).all())


def _part_mass(session, part_id: int) -> float | None:
    from gripdb.parts import service as parts

    return parts.get_part(session, part_id).mass_kg


def _write_files(session, args, job_id: str, job: dict) -> dict:
    """Write --report and --layout: {"report": path, "layout": path, "error": text, "skipped": text}."""
    from gripdb.errors import GripdbError
    from gripdb.jobs import files

    written: dict = {}
    if job["status"] != JobStatus.SUCCEEDED:
        return written
    for key, path, make in (("report", args.report, files.report_file), ("layout", args.layout, files.layout_file)):
        if path is None:
            continue
        try:
            drawn = make(session, job_id, path.suffix.lower().lstrip("."),
                         **({"recompute_hint": "gripdb recalculate recomputes it"} if key == "report" else {}))
        except GripdbError as exc:      # a layout of a job with nothing feasible
            written["skipped"] = f"--{key} not written: {exc.detail}"
            continue
        try:
            path.write_bytes(drawn.content)
        except OSError as exc:
            written["error"] = f"cannot write --{key} {path}: {exc.strerror or exc}"
            continue
        written[key] = path
    return written


# --- the summary --------------------------------------------------------------------------------------------

_LOAD_CASE_WORDS = {"I": ("cup horizontal, load vertical", "m·(g + a)·S"),
                    "II": ("cup horizontal, load horizontal", "m·(g + a/μ)·S"),
                    "III": ("cup vertical, load vertical", "(m/μ)·(g + a)·S")}


def holding_lines(request: dict, result: dict, *, names: dict[int, str], given: set[str],
                  part_mass_kg: float | None) -> list[str]:
    """What must be held and the assumptions behind it: the required force F_req, the model that
    gave it and each value it used, marked ``(default)`` where the command line did not set it."""
    from gripdb.core import holding

    force = result.get("required_force_n")
    head = f"  required force: F_req = {force:.1f} N" if force is not None else "  required force: not computed"
    if result.get("mode") == "load":
        load = request.get("load") or {}

        def value(name: str, default: float, symbol: str, unit: str = "", default_words: str = "default") -> str:
            shown = load.get(name) if load.get(name) is not None else default
            return f"{symbol} = {shown:g}{unit}" + ("" if f"load.{name}" in given else f" ({default_words})")

        mass = load.get("mass_kg") if load.get("mass_kg") is not None else part_mass_kg
        items = [f"m = {mass:g} kg" + ("" if "load.mass_kg" in given else " (the stored part's)"),
                 value("acceleration_m_s2", holding.DEFAULT_ACCELERATION_M_S2, "a", " m/s² along gravity",
                       "default: an emergency stop"),
                 value("gravity_m_s2", holding.STANDARD_GRAVITY_M_S2, "g", " m/s²")]
        case = load.get("load_case")
        if case:
            words, formula = _LOAD_CASE_WORDS[case]
            model = f"load case {case} ({words}): F_req = {formula}"
            items.append(value("safety_factor", holding.DEFAULT_SAFETY_FACTOR, "S"))
            if case in ("II", "III"):
                items.append(value("friction_coefficient", holding.DEFAULT_FRICTION_COEFFICIENT, "μ"))
        else:
            model = "seed 000 Eq. 1: F_req = m·|g + a|·(S1·cos β + S2·sin β / μ)"
            items += [value("safety_falling_off", holding.DEFAULT_SAFETY_FALLING_OFF, "S1"),
                      value("safety_sliding", holding.DEFAULT_SAFETY_SLIDING, "S2"),
                      value("load_angle_deg", 0.0, "β", "°"),
                      value("friction_coefficient", holding.DEFAULT_FRICTION_COEFFICIENT, "μ")]
        distribution = load.get("distribution") or "rigid"
        share = ("shared among the cups as by a rigid gripper body (each cup holds its own share)"
                 if distribution == "rigid" else "summed over the cups (every cup at the same vacuum)")
        return [f"{head}, {model}", "    assuming " + ", ".join(items), f"    {share}"
                + ("" if "load.distribution" in given else " (default)")]
    ref = request.get("reference") or {}
    placed = result.get("reference") is not None or any(
        c.get("feasible") for c in result.get("reference_configurations") or [])
    gripper = _reference_gripper_words(ref, result, names)
    lines = [f"{head}, what the reference design {ref.get('cup_count')} × {gripper} holds at Δp_ref = "
             f"{ref.get('target_mbar'):g} mbar (F_req = Δp_ref · Σ nGOI·A0, docs/model.md §1)"]
    if not placed:
        lines.append("    the reference could not be placed on this part: F_req is what its cups hold on a plane "
                     "surface; savings are against continuous suction only")
    return lines


def _reference_gripper_words(ref: dict, result: dict, names: dict[int, str]) -> str:
    gripper_id = ref.get("gripper_id")
    for entry in result.get("reference_configurations") or []:
        gripper_id = entry.get("gripper_id", gripper_id)
        diameter = entry.get("diameter_mm")
        if gripper_id in names:
            return f"{names[gripper_id]} (d {diameter:g} mm)"
    if ref.get("diameter_mm") is not None:
        return f"d {ref['diameter_mm']:g} mm"
    return names.get(gripper_id, f"gripper {gripper_id}")


#: request fields the answer's warnings name, as the options that set them (longest first)
_WARNING_FIELDS = ((r"pressure_grid\.target_mbar(?:\.(?:stop|start|step))?", "--target-mbar"),
                   (r"pressure_grid\.minimum_mbar(?:\.(?:stop|start|step))?", "--minimum-mbar"),
                   (r"\brobustness_samples\b", "--robustness-samples"), (r"\bmin_robustness\b", "--min-robustness"))


def in_option_words(text: str) -> str:
    """A warning of the answer with the request fields it names as the command line's options."""
    import re

    for pattern, flag in _WARNING_FIELDS:
        text = re.sub(pattern, flag, text)
    return text


def _needs_lines(job: dict, names: dict[int, str]) -> list[str]:
    """Why nothing is feasible, per placed (n, gripper): the least Δp_min it needs (the planned
    layout's, and the robust one when asked), against the grid's largest Δp_min."""
    result = job["result"]
    minimum_axis = (job["request"].get("pressure_grid") or {}).get("minimum_mbar") or {}
    seen, lines = set(), []
    for c in result.get("configurations") or []:
        key = (c["cup_count"], c["gripper_id"])
        if not c.get("feasible") or key in seen:
            continue
        seen.add(key)
        name = f"{c['cup_count']} × {names.get(c['gripper_id'], 'gripper ' + str(c['gripper_id']))}"
        if c.get("unbalanced_moment_nmm"):
            lines.append(f"    {name}: tilts (cannot carry {c['unbalanced_moment_nmm']:.4g} N·mm of the load's moment)")
            continue
        nominal = c.get("required_minimum_mbar")
        robust = (c.get("robustness") or {}).get("required_minimum_mbar_robust")
        need = f"    {name}: needs Δp_min ≥ {nominal:.4g} mbar (planned layout)" if nominal is not None else \
            f"    {name}: no requirement computed"
        if robust is not None and nominal is not None and robust > nominal:
            share = 100 * ((c.get("robustness") or {}).get("min_robustness") or 0.0)
            need += f", ≥ {robust:.4g} mbar to hold in {share:g} % of the perturbed placements (--min-robustness)"
        lines.append(need)
    if lines and minimum_axis.get("stop") is not None:
        lines.append(f"    the grid's Δp_min goes up to {minimum_axis['stop']:g} mbar (--minimum-mbar)")
    return lines


def summary_lines(job: dict, seconds: float, *, names: dict[int, str], given: set[str],
                  part_mass_kg: float | None, settings=None, written: dict | None = None) -> list[str]:
    """The human summary of a finished job (what ``gripdb dimension`` prints)."""
    written = written or {}
    lines = [f"job {job['id']}: {job['status']} in {seconds:.1f} s"]
    if job["status"] != JobStatus.SUCCEEDED:
        lines.append(f"  error: {job['error']}")
        return lines
    result = job["result"]
    best, ref, sav = result["best"], result["reference"], result["savings"]
    lines += holding_lines(job["request"], result, names=names, given=given, part_mass_kg=part_mass_kg)
    if best is None:
        lines.append("  no feasible configuration: no (n, d, Δp, Δp_min) holds the part within the pressure grid")
        lines += _needs_lines(job, names)
    else:
        gripper = names.get(best["gripper_id"], f"gripper {best['gripper_id']}")
        hose = best.get("hose_inner_diameter_mm")
        lines.append(f"  best: {best['cup_count']} × {gripper} (d {best['diameter_mm']:g} mm, gripper id "
                     f"{best['gripper_id']}), ejector {best['ejector_name']}"
                     + (f", hoses ⌀{hose:g} mm" if hose is not None else "")
                     + f", Δp {best['target_mbar']:g} mbar, Δp_min {best['minimum_mbar']:g} mbar")
        lines.append(f"        air {best['air_consumption_l']:.3f} l per cycle, ejector on "
                     f"{best['ejector_on_time_s']:.3f} s")
        robustness = best.get("robustness")
        if robustness and robustness.get("share") is not None:
            lines.append(f"        robustness: holds in {100 * robustness['share']:.1f} % of {robustness['samples']} "
                         f"placements perturbed by σ = {robustness['tolerance_mm']:g} mm (asked: "
                         f"{100 * (robustness.get('min_robustness') or 0.0):g} %, --min-robustness)")
        elif robustness is None:
            lines.append("        robustness: not sampled (--robustness-samples 0): judged by the planned layout "
                         "alone")
        year = best.get("per_year")
        if year:
            figures = [f"{year['air_m3']:.4g} m³ air", f"{year['energy_kwh']:.4g} kWh"]
            if year.get("cost") is not None:
                figures.append(f"{year['cost']:.4g} {year.get('currency') or ''}".rstrip())
            if year.get("co2_kg") is not None:
                figures.append(f"{year['co2_kg']:.4g} kg CO₂")
            lines.append("        per year: " + ", ".join(figures))
    if ref:
        ref_name = names.get(ref["gripper_id"], f"gripper {ref['gripper_id']}")
        lines.append(f"  reference: {ref['cup_count']} × {ref_name} (d {ref['diameter_mm']:g} mm): air "
                     f"{ref['air_consumption_l']:.3f} l, on {ref['ejector_on_time_s']:.3f} s")
    if best is not None:
        against = []
        for key, what in (("vs_reference_percent", "the reference"), ("vs_continuous_percent", "continuous suction")):
            pct = sav.get(key)
            if pct is not None:     # the reference is no candidate: the best may use more air than it
                against.append(f"{abs(pct):.1f} % {'less' if pct >= 0 else 'more'} air than {what}")
        if against:
            lines.append("  savings: " + ", ".join(against))
    for warning in result["warnings"]:
        lines.append(f"  warning: {in_option_words(warning)}")
    if (job.get("provenance") or {}).get("illustrative_data"):
        lines.append("  note: computed from the ILLUSTRATIVE default data set, not measurements")
    for key in ("report", "layout"):
        if written.get(key):
            lines.append(f"  {key} written to {written[key]}")
    for key in ("skipped", "error"):
        if written.get(key):
            lines.append(f"  {written[key]}")
    where = f"GRIPDB_DATA_DIR={settings.data_dir} " if settings is not None else ""
    files = "report.png|svg" + (", layout.glb|stl" if best is not None else "")
    lines.append(f"  files: {files} at /v1/dimensionings/{job['id']}/… while `{where}gripdb serve` runs on this "
                 "database; --report FILE and --layout FILE write them now")
    return lines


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
