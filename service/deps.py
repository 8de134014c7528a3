"""Dependencies: the request's database session (owning the transaction) and write auth."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Header, Request
from fastapi.security import APIKeyHeader
from sqlalchemy.orm import Session

from gripdb.auth import key_matches
from gripdb.errors import Forbidden, Unauthorized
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
                           errors=[{"field": "X-API-Key", "problem": "missing"}],
                           headers={"WWW-Authenticate": "ApiKey"})
    if not key_matches(key, request.app.state.api_keys):
        raise Forbidden("the X-API-Key is not valid", errors=[{"field": "X-API-Key", "problem": "not a valid key"}])


WriteKey = Depends(require_write_key)


def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
IfMatch = Annotated[str | None, Header(alias="If-Match", description='ETag of the version you read, e.g. "v3"')]
