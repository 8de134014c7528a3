"""Text every backend stores: the characters PostgreSQL refuses in a text value are refused at
the input, on every backend, so a SQLite data set always imports into PostgreSQL.

PostgreSQL's text types cannot hold U+0000 (NUL), and no UTF-8 database can hold a lone UTF-16
surrogate (U+D800–U+DFFF, which JSON's ``"\\ud800"`` decodes to); SQLite stored the first and
failed on the second."""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

_UNSTORABLE = re.compile("[\x00\ud800-\udfff]")

#: the refused characters, as an error body's ``limit``
FORBIDDEN = {"forbidden_characters": "U+0000 (NUL), U+D800-U+DFFF (lone surrogates)"}


def unstorable(text: str) -> str | None:
    """Why the database cannot store ``text`` (its first refused character and where), or None."""
    found = _UNSTORABLE.search(text)
    if found is None:
        return None
    char = found.group()
    name = "U+0000 (NUL)" if char == "\x00" else f"U+{ord(char):04X} (a lone surrogate)"
    return f"contains {name} at position {found.start()}, which the database cannot store"


def check_storable(text: str) -> str:
    """``text`` unchanged, or ValueError saying why the database cannot store it (a pydantic
    ``AfterValidator``)."""
    problem = unstorable(text)
    if problem:
        raise ValueError(problem)
    return text


def unstorable_in(value: Any, path: str = "") -> Iterator[tuple[str, Any, str]]:
    """(field path, value, problem) of every string in a decoded JSON document — keys as well as
    values — that the database cannot store; ``path`` dotted as the problem bodies name fields
    (``reference.cup_count``, ``loads.0.name``)."""
    if isinstance(value, str):
        problem = unstorable(value)
        if problem:
            yield path or "body", value, problem
    elif isinstance(value, dict):
        for key, item in value.items():
            key_text = str(key)
            key_problem = unstorable(key_text)
            child = f"{path}.{key_text}" if path else key_text
            if key_problem:
                yield child, key_text, f"field name {key_problem}"
            yield from unstorable_in(item, child)
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from unstorable_in(item, f"{path}.{index}" if path else str(index))
