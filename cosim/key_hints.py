"""'Did you mean' for an unknown key of a scenario, batch or search file: the keys the mapping at
that place may have, read from the pydantic model that checks the file, and the closest of them
to the key that was written (docs/formats.md "Checks")."""
from __future__ import annotations

import difflib
import types
import typing
from typing import Any

from pydantic import BaseModel


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation can hold: itself, or inside Optional, unions, lists,
    tuples and Annotated."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    origin = typing.get_origin(annotation)
    if origin is None and not isinstance(annotation, types.UnionType):
        return []
    out: list[type[BaseModel]] = []
    for arg in typing.get_args(annotation):
        out += _models_in(arg)
    return out


def _keys(model: type[BaseModel]) -> dict[str, Any]:
    """The keys a file may give for `model` (aliases as written, e.g. `class`), with the
    annotation of each."""
    out = {}
    for name, f in model.model_fields.items():
        alias = f.validation_alias if isinstance(f.validation_alias, str) else f.alias
        out[alias or name] = f.annotation
    return out


def keys_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """The keys allowed in the mapping that holds the last item of `loc` (a pydantic error's
    location under `model`); [] where the place cannot be told (a union of several models)."""
    current = [model]
    for part in loc[:-1]:
        if isinstance(part, int) or not current:
            continue          # a list index: the item's model is what the list holds
        nxt: list[type[BaseModel]] = []
        for m in current:
            ann = _keys(m).get(part)
            if ann is not None:
                nxt += _models_in(ann)
        if not nxt and any(part == m.__name__ for m in current):
            continue          # a union's branch label in the location
        current = nxt
    if len(current) != 1:
        return []
    return list(_keys(current[0]))


def did_you_mean(model: type[BaseModel] | None, loc: tuple) -> str:
    """" (did you mean 'driver'?)" for an unknown key at `loc`, or "" if none is close."""
    if model is None or not loc or not isinstance(loc[-1], str):
        return ""
    close = difflib.get_close_matches(loc[-1], keys_at(model, loc), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
