"""`cosim schema [scenario|batch]`: the JSON schema of scenario and batch files, from the pydantic
models that validate them, for editors (e.g. the YAML language server's `# yaml-language-server:
$schema=...` comment; docs/formats.md "JSON schema")."""
from __future__ import annotations

import json


def schema(kind: str) -> dict:
    """The JSON schema (draft 2020-12, as pydantic writes it) of a `kind` file."""
    if kind == "scenario":
        from .scenario import Scenario
        out = Scenario.model_json_schema(by_alias=True)
        out.setdefault("title", "cosim scenario file")
    elif kind == "batch":
        from .batch.batch_file import _BatchModel
        out = _BatchModel.model_json_schema(by_alias=True)
        out["title"] = "cosim batch file"
    else:
        raise ValueError(f"unknown kind {kind!r} (scenario or batch)")
    out["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return out


def schema_text(kind: str) -> str:
    return json.dumps(schema(kind), indent=2, sort_keys=False) + "\n"
