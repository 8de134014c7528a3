"""Access policy of every operation, declared once: who may call it and whether it is limited.

``POLICY`` maps each (method, path) of the API to one :class:`RoutePolicy`. :func:`install_policy`
enforces it with one app-level dependency (routers do not repeat it) and writes it into the
OpenAPI document (``security`` and the 401/403/429 problems of every operation), so a client
generator and the tests read the same table. A route missing from the table is treated as a
write (closed by default), and ``tests/api/test_policy.py`` fails naming it.

Three kinds of access:

* **open** — reads, and the scalar calculators (microseconds, nothing stored);
* **write** — anything that changes stored data: a write key (``GRIPDB_API_KEYS``);
* **compute** — synchronous work of seconds (a new geometry, segmentation, placements, the
  grid calculator): a compute key (``GRIPDB_COMPUTE_KEYS``) or a write key, and the per-key
  rate and concurrency limits of :mod:`service.limits`. Job submissions are writes that are
  also limited (they store a job and queue minutes of work).

The geometry and preview reads are open with the part's stored parameters, which are computed
once per part and then served from the geometry cache, so a front end can show a part without a
key; a request naming a geometry parameter may compute (and store) a new geometry, so it needs a
compute key. The cached reads still cost up to a second of CPU each (the diameter's surface
classes and the picture are drawn per request), so keyless callers share one limiter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from fastapi import Depends, FastAPI, Request
from fastapi.routing import APIRoute

from gripdb.auth import key_matches
from gripdb.errors import Forbidden, Unauthorized
from service.limits import ComputeLimiter, LimitExceeded
from service.problems import problem, problem_response

API_KEY_HEADER = "X-API-Key"
#: name of the security scheme in the OpenAPI document (the one ``service.deps`` declares)
SECURITY_SCHEME = "APIKeyHeader"

Key = Literal["none", "compute", "write"]


@dataclass(frozen=True)
class RoutePolicy:
    """key: the key an operation needs ("compute" also takes a write key); limited: counted by
    the per-key rate and concurrency limits; compute_if_query: an open read that becomes a
    compute operation when one of these query parameters is given."""

    key: Key
    limited: bool = False
    compute_if_query: frozenset[str] = frozenset()

    @property
    def kind(self) -> str:
        if self.compute_if_query:
            return "open, compute with parameters"
        if self.key == "write":
            return "write, limited" if self.limited else "write"
        return "compute" if self.key == "compute" else "open"


OPEN = RoutePolicy("none")
WRITE = RoutePolicy("write")
COMPUTE = RoutePolicy("compute", limited=True)
WRITE_LIMITED = RoutePolicy("write", limited=True)
#: the geometry parameters of the part endpoints (service.routers.parts.geometry_query)
GEOMETRY_PARAMETERS = frozenset({"grip_side", "tilt_limit_deg", "edge_margin_mm", "tolerance_zone_mm", "pitch_mm"})
OPEN_UNLESS_GEOMETRY = RoutePolicy("none", limited=True, compute_if_query=GEOMETRY_PARAMETERS)

DATA_TABLES = ("grippers", "surface-classes", "holding-factors", "leakage-rates", "ejectors", "ejector-curve-points")


def _data_table_policy() -> dict[tuple[str, str], RoutePolicy]:
    out: dict[tuple[str, str], RoutePolicy] = {}
    for table in DATA_TABLES:
        base = f"/v1/{table}"
        out.update({("GET", base): OPEN, ("POST", base): WRITE, ("POST", base + ":import"): WRITE,
                    ("GET", base + "/{row_id}"): OPEN, ("PUT", base + "/{row_id}"): WRITE,
                    ("PATCH", base + "/{row_id}"): WRITE, ("DELETE", base + "/{row_id}"): WRITE,
                    ("GET", base + "/{row_id}/versions"): OPEN})
    return out


#: (method, path as routed) → policy; HEAD follows GET
POLICY: dict[tuple[str, str], RoutePolicy] = {
    ("GET", "/healthz"): OPEN,
    ("GET", "/readyz"): OPEN,
    # the configurator page and its files (service.routers.page; not API operations, so not in the
    # OpenAPI document): static package data
    ("GET", "/"): OPEN,
    ("GET", "/static/{file_path}"): OPEN,
    **_data_table_policy(),
    ("GET", "/v1/ejectors/{row_id}/curve"): OPEN,
    ("PUT", "/v1/ejectors/{row_id}/curve"): WRITE,
    ("GET", "/v1/dataset"): OPEN,
    # scalar calculators: one operating point, no storage, well under a millisecond of model
    ("POST", "/v1/calculations/air-consumption"): OPEN,
    ("POST", "/v1/calculations/holding-force"): OPEN,
    ("POST", "/v1/calculations/grid"): COMPUTE,
    # linear programmes (docs/model.md §11): a key, as other computations
    ("POST", "/v1/calculations/jaw-force"): COMPUTE,
    ("POST", "/v1/calculations/contact-forces"): COMPUTE,
    ("GET", "/v1/parts"): OPEN,
    ("POST", "/v1/parts"): WRITE,
    ("GET", "/v1/parts/{part_id}"): OPEN,
    ("DELETE", "/v1/parts/{part_id}"): WRITE,
    ("GET", "/v1/parts/{part_id}/geometry"): OPEN_UNLESS_GEOMETRY,
    ("GET", "/v1/parts/{part_id}/preview.svg"): OPEN_UNLESS_GEOMETRY,
    ("GET", "/v1/parts/{part_id}/preview.png"): OPEN_UNLESS_GEOMETRY,
    ("POST", "/v1/parts/{part_id}/segmentation"): COMPUTE,
    ("POST", "/v1/parts/{part_id}/placements"): COMPUTE,
    ("POST", "/v1/dimensionings"): WRITE_LIMITED,
    ("GET", "/v1/dimensionings"): OPEN,
    ("GET", "/v1/dimensionings/{job_id}"): OPEN,
    ("GET", "/v1/dimensionings/{job_id}/results"): OPEN,
    ("GET", "/v1/dimensionings/{job_id}/configurations/{index}/grid"): OPEN,
    ("GET", "/v1/dimensionings/{job_id}/reference-configurations/{index}/grid"): OPEN,
    # a read of the job's row twice a second while the stream lasts (a session per read, none held)
    ("GET", "/v1/dimensionings/{job_id}/events"): OPEN,
    ("GET", "/v1/dimensionings/{job_id}/report.svg"): OPEN,
    ("GET", "/v1/dimensionings/{job_id}/report.png"): OPEN,
    ("GET", "/v1/dimensionings/{job_id}/layout.glb"): OPEN,
    ("GET", "/v1/dimensionings/{job_id}/layout.stl"): OPEN,
    ("POST", "/v1/recalculations"): WRITE_LIMITED,
    ("GET", "/v1/recalculations/{recalculation_id}"): OPEN,
}

#: what a route missing from ``POLICY`` gets: closed, until someone decides
UNLISTED = WRITE


def policy_for(method: str, path: str) -> RoutePolicy:
    return POLICY.get(("GET" if method == "HEAD" else method, path), UNLISTED)


def _key_kind(request: Request, key: str) -> str | None:
    """The kind of ``key``: ``"write"``, ``"compute"`` or None (not a key of this service)."""
    if key_matches(key, request.app.state.api_keys):
        return "write"
    if key_matches(key, request.app.state.compute_keys):
        return "compute"
    return None


def _check_key(request: Request, needed: Key) -> str:
    """The caller's valid key, or a 401 (none given) / 403 (not one, or too weak)."""
    key = request.headers.get(API_KEY_HEADER)
    what = "a write key" if needed == "write" else "a compute or write key"
    if not key:
        raise Unauthorized(f"this operation needs {what} in the X-API-Key header",   # + WWW-Authenticate
                           errors=[{"field": API_KEY_HEADER, "problem": "missing"}])
    kind = _key_kind(request, key)
    if kind is None:
        raise Forbidden("the X-API-Key is not valid", errors=[{"field": API_KEY_HEADER, "problem": "not a valid key"}])
    if needed == "write" and kind != "write":
        raise Forbidden("this operation needs a write key; the X-API-Key is a compute key",
                        errors=[{"field": API_KEY_HEADER, "problem": "a compute key cannot write"}])
    return key


def _open_caller(request: Request) -> str | None:
    """On an open operation: the caller's key when it is a valid one (its own limits), else None
    (the keyless callers' shared limits); an invalid key is not refused where none is needed."""
    key = request.headers.get(API_KEY_HEADER)
    return key if key and _key_kind(request, key) is not None else None


async def enforce_route_policy(request: Request):
    """The app-level dependency: checks the key the route's policy asks for and holds one of
    the caller's compute slots while the handler runs. Runs before the body is validated, so a
    caller without a key learns that first. Keyless callers of limited open reads share the
    limiter of the key ``None``."""
    route = request.scope.get("route")
    path = getattr(route, "path_format", None)
    if path is None:       # no route matched: the 404/405 handler answers
        yield
        return
    policy = policy_for(request.method, path)
    needed = policy.key
    if policy.compute_if_query and policy.compute_if_query & set(request.query_params):
        needed = "compute"
    key = _check_key(request, needed) if needed != "none" else None
    if not policy.limited:
        yield
        return
    if needed == "none":
        key = _open_caller(request)
    limiter: ComputeLimiter = request.app.state.compute_limiter
    with limiter.slot(key):
        yield


def policy_openapi(schema: dict[str, Any]) -> dict[str, Any]:
    """Declare each operation's policy in the OpenAPI document: ``security`` (none for open
    operations, ``[{}, key]`` — either — for the reads that compute with parameters), the
    401/403 of every keyed operation and the 429 of every limited one, and ``x-gripdb-access``."""
    schemes = schema.setdefault("components", {}).setdefault("securitySchemes", {})
    schemes[SECURITY_SCHEME] = {"type": "apiKey", "in": "header", "name": API_KEY_HEADER,
                                "description": "A write key (GRIPDB_API_KEYS, or the data directory's api-key "
                                               "file) or, for compute operations, a compute key "
                                               "(GRIPDB_COMPUTE_KEYS)"}
    for path, operations in schema.get("paths", {}).items():
        for method, operation in operations.items():
            policy = policy_for(method.upper(), path)
            operation["x-gripdb-access"] = policy.kind
            responses = operation.setdefault("responses", {})
            if policy.compute_if_query:
                operation["security"] = [{}, {SECURITY_SCHEME: []}]
                names = ", ".join(sorted(policy.compute_if_query))
                operation["description"] = (operation.get("description", "") + "\n\nOpen with the part's stored "
                                            f"parameters; with any of {names} it needs a compute or write key.").strip()
            elif policy.key == "none":
                operation.pop("security", None)
            else:
                operation["security"] = [{SECURITY_SCHEME: []}]
            if policy.key != "none" or policy.compute_if_query:
                for code in (401, 403):
                    responses.setdefault(str(code), problem_response(code))
            if policy.limited:
                responses.setdefault("429", problem_response(429, "Problem: a rate or concurrency limit; see "
                                                                  "Retry-After"))
    return schema


def _api_routes(routes, prefix: str = ""):
    """(path prefix, APIRoute) of every operation, through included routers: FastAPI 0.168 keeps an
    included router as one entry of ``app.routes`` (its ``original_router`` holds the routes), so
    reading ``app.routes`` alone found none of the routers' operations."""
    for route in routes:
        if isinstance(route, APIRoute):
            yield prefix, route
        elif hasattr(route, "original_router"):
            context = getattr(route, "include_context", None)
            yield from _api_routes(route.original_router.routes, prefix + (getattr(context, "prefix", "") or ""))


def unlisted_routes(app: FastAPI) -> list[tuple[str, str]]:
    """Every (method, path) the app routes that ``POLICY`` does not list."""
    return sorted((method, prefix + route.path_format) for prefix, route in _api_routes(app.routes)
                  for method in route.methods if method != "HEAD" and (method, prefix + route.path_format) not in POLICY)


def routed_operations(app: FastAPI) -> set[tuple[str, str]]:
    """Every (method, path) the app routes, those left out of the OpenAPI document included."""
    return {(method, prefix + route.path_format) for prefix, route in _api_routes(app.routes)
            for method in route.methods if method != "HEAD"}


def install_policy(app: FastAPI) -> None:
    """Keys, the limiter and the 429 handler; ``PolicyDep`` is added to the app's dependencies by
    ``create_app`` and ``policy_openapi`` to its OpenAPI document."""
    settings = app.state.settings
    app.state.compute_keys = settings.compute_key_list
    app.state.compute_limiter = ComputeLimiter(rate_per_min=settings.compute_rate_per_min,
                                               concurrency=settings.compute_concurrency)

    @app.exception_handler(LimitExceeded)
    async def _limited(request: Request, exc: LimitExceeded):
        return problem(429, "Too many requests", exc.detail, slug="rate-limited", instance=str(request.url.path),
                       errors=[exc.error], headers={"Retry-After": str(exc.retry_after_s)})


PolicyDep = Depends(enforce_route_policy, scope="function")
