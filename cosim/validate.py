"""`cosim validate`: scenario, batch or search file, every problem reported."""
from __future__ import annotations

from pathlib import Path

from .errors import InputError
from .scenario import parse_scenario, read_yaml


def validate_file(path: Path) -> list[str]:
    """Problems of a scenario, batch or search file (empty if it is valid)."""
    try:
        data = read_yaml(path)
        from .batch.batch_file import load_batch, looks_like_batch
        from .search.search_file import load_search, looks_like_search

        if looks_like_search(data):
            load_search(path)
        elif looks_like_batch(data):
            load_batch(path)
        else:
            if not isinstance(data, dict):
                raise InputError(f"{path}: (top level): must be a mapping of scenario fields "
                                 f"(got {type(data).__name__})")
            parse_scenario(data, str(path))
    except InputError as e:
        return e.problems
    return []
