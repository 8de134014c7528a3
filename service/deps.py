"""Dependencies: the request's database session (owning the transaction) and write auth."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Header, Request
from fastapi.security import APIKeyHeader
from sqlalchemy.orm import Session

from gripdb.auth import key_matches
from gripdb.errors import Forbidden, InvalidInput, Unauthorized
from gripdb.settings import Settings


def get_session(request: Request) -> Iterator[Session]:
    """One session per request: commit when the handler returns, roll back when it raises.
    Declared with ``scope="function"`` so the commit happens before the response is sent: a
    commit that fails is the client's error response, never a silent loss after a 200."""
    session = request.app.state.session_factory()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


SessionDep = Annotated[Session, Depends(get_session, scope="function")]

_api_key_header = APIKeyHeader(name="X-API-Key", auto_error=False,
                               description="Write key (GRIPDB_API_KEYS or the data directory's api-key file)")


def require_write_key(request: Request, key: Annotated[str | None, Depends(_api_key_header)]) -> None:
    if not key:
        raise Unauthorized("this operation needs a write key in the X-API-Key header",
                           errors=[{"field": "X-API-Key", "problem": "missing"}])
    if not key_matches(key, request.app.state.api_keys):
        raise Forbidden("the X-API-Key is not valid", errors=[{"field": "X-API-Key", "problem": "not a valid key"}])


WriteKey = Depends(require_write_key)


def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
IfMatch = Annotated[str | None, Header(alias="If-Match", description='ETag of the version you read, e.g. "v3"')]


async def reject_unknown_query_parameters(request: Request) -> None:
    """A 422 naming every query parameter the operation does not declare: a misspelt filter
    (``/v1/grippers?nmae=SAB 30``) was ignored and answered with the whole table, as if it had
    matched. The declared names are read from the app's own OpenAPI document (one source of
    truth with what clients are generated from), once per operation. ``async`` so the check costs
    no thread-pool hop on the calculator endpoints."""
    if not request.query_params:
        return
    route = request.scope.get("route")
    path = getattr(route, "path_format", None)
    if path is None:        # no route matched: the 404/405 handler answers
        return
    method = "get" if request.method == "HEAD" else request.method.lower()
    known: dict[tuple[str, str], frozenset[str]] = request.app.state.query_parameter_names
    names = known.get((path, method))
    if names is None:
        operation = request.app.openapi().get("paths", {}).get(path, {}).get(method, {})
        names = frozenset(p["name"] for p in operation.get("parameters", []) if p.get("in") == "query")
        known[(path, method)] = names
    unknown = sorted(set(request.query_params) - names)
    if unknown:
        allowed = ", ".join(sorted(names)) or "none"
        raise InvalidInput(f"unknown query parameter(s) {', '.join(unknown)}; this operation takes: {allowed}",
                           errors=[{"field": name, "value": request.query_params.get(name),
                                    "problem": "unknown query parameter", "limit": {"allowed": sorted(names)}}
                                   for name in unknown])
