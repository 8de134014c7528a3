"""A small API with two planted defects, for tests/test_fuzz_guard.py: the fuzz guard
(.ci/fuzz.py) must fail on each and pass the correct twin.

- ``GET /readings/{n}``: correct (a reading of n mbar; n outside 0–1000 is FastAPI's 422);
- ``GET /server-error/{n}``: a 500 for n > 10, the planted 5xx;
- ``GET /schema-violation/{n}``: for n > 10 a ``value_mbar`` that is a string where its declared
  response schema says number, the planted response-schema violation (returned as a raw
  JSONResponse, so FastAPI does not validate it on the way out).

    .venv/bin/python -m uvicorn tests.fuzz_planted_app:app --port 8001
"""

from __future__ import annotations

from typing import Annotated

from fastapi import FastAPI, Path
from fastapi.responses import JSONResponse
from pydantic import BaseModel

app = FastAPI(title="fuzz guard's planted defects", version="1")

ReadingIndex = Annotated[int, Path(ge=0, le=1000)]


class Reading(BaseModel):
    value_mbar: float


@app.get("/readings/{n}", operation_id="reading", response_model=Reading)
def reading(n: ReadingIndex) -> Reading:
    return Reading(value_mbar=float(n))


@app.get("/server-error/{n}", operation_id="server_error", response_model=Reading)
def server_error(n: ReadingIndex) -> Reading:
    if n > 10:
        raise RuntimeError("planted server error")
    return Reading(value_mbar=float(n))


@app.get("/schema-violation/{n}", operation_id="schema_violation", response_model=None,
         responses={200: {"model": Reading}})
def schema_violation(n: ReadingIndex) -> JSONResponse:
    return JSONResponse({"value_mbar": "planted: not a number" if n > 10 else float(n)})
