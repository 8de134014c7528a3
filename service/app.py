"""The FastAPI application: ``create_app(settings)``.

The lifespan opens the database engine (and, once the job engine exists, the Dask client);
nothing heavy happens at import time."""

from __future__ import annotations

import importlib
import logging
from contextlib import asynccontextmanager

from fastapi import Depends, FastAPI, Request
from pydantic import Field
from fastapi.middleware.cors import CORSMiddleware
from sqlalchemy import Engine, text

from gripdb import __version__
from gripdb.auth import ensure_api_keys
from gripdb.db import make_engine, make_session_factory
from gripdb.settings import CACHE_LIMIT_INFO, Settings, get_settings
from service.compression import GZip
from service.deps import reject_unknown_query_parameters, reject_unstorable_text
from service.http import if_match_required_openapi
from service.limits import BodySizeLimit
from service.policy import PolicyDep, install_policy, policy_openapi
from service.problems import install_problem_handlers, problem, problem_openapi, problem_responses
from service.schemas import Output
from service.routers.dimensionings import events_openapi

log = logging.getLogger("gripdb.service")

#: routers included when their module exists (each issue adds its own)
ROUTER_MODULES = (
    "service.routers.data",
    "service.routers.calculations",
    "service.routers.parts",
    "service.routers.dimensionings",
    "service.routers.reports",
    "service.routers.page",
)

class Health(Output):
    status: str
    version: str


class Readiness(Output):
    status: str
    database: str = Field(description="the database's dialect: sqlite or postgresql")


TAGS = [
    {"name": "grippers", "description": "Suction cups and their dimensions"},
    {"name": "surface-classes", "description": "Vocabulary of surface geometries (docs/model.md §1)"},
    {"name": "holding-factors", "description": "nGOI per gripper and surface class"},
    {"name": "leakage-rates", "description": "Pressure-drop rate per gripper and roughness range"},
    {"name": "ejectors", "description": "Vacuum generators"},
    {"name": "dataset", "description": "Version of the measured-data set"},
    {"name": "calculations", "description": "Synchronous pneumatic calculators"},
    {"name": "parts", "description": "Meshes and their geometry"},
    {"name": "dimensionings", "description": "Dimensioning jobs"},
    {"name": "health", "description": "Liveness and readiness"},
]


def create_app(settings: Settings | None = None, *, engine: Engine | None = None) -> FastAPI:
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        own_engine = engine is None
        app.state.engine = engine or make_engine(settings.resolved_database_url)
        app.state.session_factory = make_session_factory(app.state.engine)
        # the geometry cache's bound from these settings, not the environment's
        app.state.session_factory.configure(info={CACHE_LIMIT_INFO: settings.geometry_cache_max_bytes})
        app.state.api_keys = ensure_api_keys(settings)
        for hook in app.state.startup_hooks:
            await hook(app)
        try:
            yield
        finally:
            for hook in reversed(app.state.shutdown_hooks):
                await hook(app)
            if own_engine:
                app.state.engine.dispose()

    app = FastAPI(
        title="gripdb",
        version=__version__,
        summary="Energy-efficient dimensioning of vacuum gripping systems",
        description=("Measured gripper data, part geometry, constrained-GA cup placement and the "
                     "evacuation/leakage air-consumption model of Gabriel et al. (Machines 2021, 9, 149). "
                     "Units are in the field names (mbar, mm, cm³, l/min, s, N, kg). Errors are RFC 9457 "
                     "problem documents."),
        openapi_tags=TAGS,
        lifespan=lifespan,
        # the route policy first: a caller without the key learns that before any validation
        dependencies=[PolicyDep, Depends(reject_unknown_query_parameters), Depends(reject_unstorable_text)],
    )
    app.state.settings = settings
    app.state.query_parameter_names = {}
    app.state.startup_hooks = []
    app.state.shutdown_hooks = []
    install_problem_handlers(app)
    install_policy(app)
    app.add_middleware(BodySizeLimit, default_limit=settings.max_body_bytes,
                       upload_limit=settings.max_upload_bytes)
    origins = [o.strip() for o in settings.cors_origins.split(",") if o.strip()]
    if origins:
        # listed origins only: "*" with credentials would let any site in (docs/engineering.md)
        app.add_middleware(CORSMiddleware, allow_origins=origins, allow_methods=["*"], allow_headers=["*"],
                           # the headers a page reads: an ETag for If-Match, a created row's Location,
                           # a result's staleness, a list's total, a busy writer's wait, a CSV's name
                           expose_headers=["ETag", "Location", "Gripdb-Stale", "X-Total-Count", "Retry-After",
                                           "Content-Disposition"])
    # outermost: compresses every answer, problems included (service.compression says what it leaves out)
    app.add_middleware(GZip)

    @app.get("/healthz", operation_id="get_health", tags=["health"], summary="The process is up",
             response_model=Health)
    def healthz():
        return Health(status="ok", version=__version__)

    @app.get("/readyz", operation_id="get_readiness", tags=["health"], summary="The database is reachable",
             response_model=Readiness, responses=problem_responses(503))
    def readyz(request: Request):
        try:
            with request.app.state.engine.connect() as conn:
                conn.execute(text("SELECT 1"))
        except Exception as exc:  # any failure to reach the database means "not ready"
            log.warning("readiness check failed: %s", exc)
            return problem(503, "Not ready", "the database is not reachable", slug="not-ready",
                           headers={"Retry-After": "5"})
        return Readiness(status="ready", database=request.app.state.engine.dialect.name)

    default_openapi = app.openapi

    def openapi() -> dict:
        if app.openapi_schema is None:
            app.openapi_schema = events_openapi(policy_openapi(if_match_required_openapi(
                problem_openapi(default_openapi()))))
        return app.openapi_schema

    app.openapi = openapi

    for module_name in ROUTER_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            continue
        app.include_router(module.router)
        if hasattr(module, "install"):
            module.install(app)
    return app
