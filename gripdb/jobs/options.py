"""The options of ``gripdb dimension``, generated from the dimensioning request's JSON schema
(:class:`gripdb.jobs.schemas.DimensioningRequest`, the model the REST API validates with): one
option per field, with the field's description, bounds and default in its help, and the value
validated by the same model. A field added to the request gets its option without a line here;
``tests/test_cli.py`` fails when a field has none.

A few fields are given another way (:data:`BY_HAND`): the part (a file or ``--part-id``), the
reference (``--reference 3x30@600``), the pressure grid (``--target-mbar 300:800:10``) and the part's
roughness and mass (stored with an uploaded file, or the request's for a stored part).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any

from gripdb.jobs.schemas import DimensioningRequest

#: request paths the options below do not generate: ``gripdb dimension`` takes them by hand
BY_HAND = ("part_id", "reference", "pressure_grid", "roughness_rz_um", "load.mass_kg")

#: nested objects of the request: their fields become options with this prefix, under this heading
NESTED = {
    "load": ("", "what must be held (load mode; any of these implies --load)"),
    "hose": ("hose-", "hoses (docs/model.md §2, §9)"),
    "operation": ("", "operation over a year (docs/model.md §10; --cycles-per-hour and --hours-per-year "
                      "switch it on)"),
    "geometry": ("", "geometry (docs/model.md §6.4–6.5; default: the part's or the pipeline's)"),
    "ga": ("ga-", "genetic algorithm (docs/model.md §6.8)"),
}
#: an option's name where the field's own would be unclear on a command line (alias: the field's)
RENAMED = {"load.friction_coefficient": "--friction", "operation.grippers": "--fleet-grippers",
           "segmentation_variants": "--variants"}
#: renamed options that also take the field's own name
ALIASED = ("load.friction_coefficient", "segmentation_variants")
#: help of a field whose model gives it no description (the load's fields are defined in
#: gripdb.calculation.loads)
HELP_FALLBACK = {"load.gravity_m_s2": "g, m/s²",
                 "load.load_case": "a vendor load case (docs/model.md §1): I cup horizontal, load vertical; II cup "
                                   "horizontal, load horizontal; III cup vertical, load vertical; without: seed 000 "
                                   "Eq. 1 (--safety-falling-off, --safety-sliding, --load-angle-deg)"}
#: the heading of the request's own fields (the rest: "computation")
TOP_GROUPS = {"cup_counts": "candidates", "gripper_ids": "candidates", "diameters_mm": "candidates",
              "ejector_ids": "candidates", "hose_inner_diameters_mm": "hoses (docs/model.md §2, §9)"}


@dataclass(frozen=True)
class RequestOption:
    """One generated option: the request ``path`` it sets (``("load", "safety_factor")``), its
    ``flag`` and argparse ``dest``, its value ``kind`` (number, integer, boolean, string, choice,
    numbers, integers) and, for a choice, the ``choices``."""

    path: tuple[str, ...]
    flag: str
    dest: str
    kind: str
    group: str
    help: str
    choices: tuple[str, ...] = ()
    length: int | None = None        # a list of exactly this many values (GA weights)

    @property
    def dotted(self) -> str:
        return ".".join(self.path)


def _resolve(schema: dict[str, Any], defs: dict[str, Any]) -> dict[str, Any]:
    """The schema itself: a ``$ref`` followed, the null of an optional field dropped."""
    if "anyOf" in schema:
        kept = [s for s in schema["anyOf"] if s.get("type") != "null"]
        if len(kept) == 1:
            merged = {k: v for k, v in schema.items() if k != "anyOf"}
            return _resolve({**kept[0], **merged}, defs)
    if "$ref" in schema:
        target = defs[schema["$ref"].rsplit("/", 1)[-1]]
        return {**target, **{k: v for k, v in schema.items() if k != "$ref"}}
    return schema


def _number(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _bounds(schema: dict[str, Any]) -> str:
    words = []
    for key, sign in (("minimum", "≥"), ("exclusiveMinimum", ">"), ("maximum", "≤"), ("exclusiveMaximum", "<")):
        if key in schema:
            words.append(f"{sign} {_number(schema[key])}")
    return ", ".join(words)


def _kind(schema: dict[str, Any]) -> tuple[str, tuple[str, ...], dict[str, Any]]:
    """(kind, choices, the schema of the values' bounds)."""
    if "enum" in schema:
        return "choice", tuple(str(v) for v in schema["enum"]), schema
    kind = schema.get("type")
    if kind == "array":
        items = schema.get("items") or {}
        if items.get("type") in ("number", "integer"):
            return ("numbers" if items["type"] == "number" else "integers"), (), items
        return "unsupported", (), schema
    if kind in ("number", "integer", "boolean", "string"):
        return kind, (), schema
    return "unsupported", (), schema


def _help(schema: dict[str, Any], kind: str, bounds_schema: dict[str, Any], dotted: str) -> str:
    parts = [schema.get("description") or HELP_FALLBACK.get(dotted, "")]
    bounds = _bounds(bounds_schema)
    if kind in ("numbers", "integers"):
        count = ""
        if schema.get("minItems") is not None and schema.get("minItems") == schema.get("maxItems"):
            count = f"exactly {schema['minItems']}"
        elif schema.get("maxItems") is not None:
            count = f"at most {schema['maxItems']}"
        parts.append(", ".join(p for p in (f"comma-separated, {count}" if count else "comma-separated",
                                             f"each {bounds}" if bounds else "") if p))
    elif bounds:
        parts.append(bounds)
    if schema.get("pattern"):
        from gripdb.validation import PATTERN_WORDS

        parts.append(PATTERN_WORDS.get(schema["pattern"], ""))
    default = schema.get("default")
    if default is not None and not isinstance(default, dict):
        shown = ",".join(_number(v) for v in default) if isinstance(default, list) else (
            ("on" if default else "off") if isinstance(default, bool) else _number(default))
        parts.append(f"default {shown}")
    return "; ".join(p for p in parts if p).replace("%", "%%")


def request_options() -> list[RequestOption]:
    """Every option generated from :class:`DimensioningRequest`'s JSON schema, in its field order
    (nested objects' fields after the request's own)."""
    schema = DimensioningRequest.model_json_schema()
    defs = schema.get("$defs", {})
    out: list[RequestOption] = []
    for name, prop in schema["properties"].items():
        if name in BY_HAND:
            continue
        prop = _resolve(prop, defs)
        if name in NESTED:
            prefix, group = NESTED[name]
            for sub, sub_prop in prop.get("properties", {}).items():
                if f"{name}.{sub}" in BY_HAND:
                    continue
                out.append(_option((name, sub), _resolve(sub_prop, defs), prefix, group))
            continue
        out.append(_option((name,), prop, "", TOP_GROUPS.get(name, "computation")))
    return [o for o in out if o.kind != "unsupported"]


def unsupported_fields() -> list[str]:
    """Request fields of a type no option is generated for (none today; the test names them)."""
    schema = DimensioningRequest.model_json_schema()
    defs = schema.get("$defs", {})
    missing = []
    for name, prop in schema["properties"].items():
        if name in BY_HAND:
            continue
        prop = _resolve(prop, defs)
        subs = [(f"{name}.{s}", _resolve(p, defs)) for s, p in prop.get("properties", {}).items()] \
            if name in NESTED else [(name, prop)]
        missing += [path for path, p in subs if path not in BY_HAND and _kind(p)[0] == "unsupported"]
    return missing


def _option(path: tuple[str, ...], schema: dict[str, Any], prefix: str, group: str) -> RequestOption:
    dotted = ".".join(path)
    flag = RENAMED.get(dotted) or f"--{prefix}{path[-1].replace('_', '-')}"
    kind, choices, bounds_schema = _kind(schema)
    length = schema.get("minItems") if schema.get("minItems") is not None and \
        schema.get("minItems") == schema.get("maxItems") else None
    return RequestOption(path, flag, "opt__" + "__".join(path), kind, group, _help(schema, kind, bounds_schema, dotted),
                         choices, length)


def _numbers(convert):
    def parse(text: str) -> list:
        try:
            return [convert(v) for v in text.split(",") if v.strip()]
        except ValueError:
            what = "whole numbers" if convert is int else "numbers"
            raise argparse.ArgumentTypeError(f"expected comma-separated {what}, got {text!r}") from None
    return parse


def _whole(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def _real(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def add_request_options(parser: argparse.ArgumentParser, options: list[RequestOption],
                        groups: dict[str, Any] | None = None, extra_help: dict[str, str] | None = None) -> None:
    """Add ``options`` to ``parser`` under their headings (``groups``: heading → argument group,
    filled in as headings are met; ``extra_help``: dotted path → words added to an option's help);
    every default is None, so an option not given leaves the
    request's own default (said in the help) in force."""
    groups = {} if groups is None else groups
    for o in options:
        group = groups.get(o.group)
        if group is None:
            group = groups[o.group] = parser.add_argument_group(o.group)
        flags = [o.flag] + ([f"--{o.path[-1].replace('_', '-')}"] if o.dotted in ALIASED else [])
        extra = (extra_help or {}).get(o.dotted)
        common = {"dest": o.dest, "default": None, "help": o.help + (f"; {extra}" if extra else "")}
        if o.kind == "boolean":
            group.add_argument(*flags, action=argparse.BooleanOptionalAction, **common)
        elif o.kind == "choice":
            group.add_argument(*flags, choices=o.choices, **common)
        elif o.kind in ("numbers", "integers"):
            group.add_argument(*flags, type=_numbers(float if o.kind == "numbers" else int),
                               metavar="A,B,…" if o.length is None else ",".join("ABCDEFGH"[:o.length]), **common)
        else:
            convert = {"number": _real, "integer": _whole, "string": str}[o.kind]
            group.add_argument(*flags, type=convert, metavar={"number": "X", "integer": "N", "string": "TEXT"}[o.kind],
                               **common)


def given(args: argparse.Namespace, options: list[RequestOption]) -> dict[tuple[str, ...], Any]:
    """path → value of every generated option given on the command line."""
    return {o.path: getattr(args, o.dest) for o in options if getattr(args, o.dest, None) is not None}


def set_path(body: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    for key in path[:-1]:
        body = body.setdefault(key, {})
    body[path[-1]] = value
