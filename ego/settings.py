"""Typed configuration trees (docs/planner.md "Configuration",
docs/architecture.md "Control configuration").

A configuration (``PlannerConfig``, ``ControlConfig``) is a frozen dataclass of *groups*; a group
is a frozen dataclass of *settings*. Each setting declares its default, unit, bounds and meaning
once, with ``setting(...)``; from that declaration come the checks here (``ValueError`` naming
every problem, never ``assert``), the scenario schema of the ``planner:`` and ``control:`` blocks
(cosim/scenario.py) and the test that keeps the tables of docs/ in step.

Setting names are unique across the groups of one tree, so a flat mapping of names (a scenario's
``planner:`` block) maps onto the tree: ``PlannerConfig.from_flat(horizon=30, ax_min=-3)``.
"""
from __future__ import annotations

import dataclasses
import math
import operator
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from typing import Any, TypeVar

__all__ = ["Group", "Setting", "Spec", "Tree", "setting", "settings_of"]

_SPEC = "setting"
_OPS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))
_COMPARE = {">": operator.gt, ">=": operator.ge, "<": operator.lt, "<=": operator.le}


@dataclass(frozen=True, slots=True)
class Spec:
    """What a setting is: its unit ("" for none), meaning, bounds and, for a tuple of numbers,
    how many there are (each within the bounds)."""

    unit: str
    doc: str
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    items: int | None = None

    def bounds(self) -> list[tuple[str, float]]:
        """[(operator, bound)], e.g. [(">", 0.0), ("<", 45.0)]."""
        return [(op, getattr(self, key)) for key, op in _OPS if getattr(self, key) is not None]

    def bounds_text(self) -> str:
        """The bounds as docs/ write them: "> 0", ">= 0, <= 1", "" for none."""
        return ", ".join(f"{op} {b:g}" for op, b in self.bounds())


def setting(default: Any, unit: str, doc: str, *, gt: float | None = None,
            ge: float | None = None, lt: float | None = None, le: float | None = None,
            items: int | None = None) -> Any:
    """A dataclass field with its declaration (see Spec)."""
    return field(default=default,
                 metadata={_SPEC: Spec(unit, doc, gt=gt, ge=ge, lt=lt, le=le, items=items)})


@dataclass(frozen=True, slots=True)
class Setting:
    """One setting of a tree, as the schema and the docs see it."""

    name: str
    group: str
    kind: type            # float, int, bool or str (the element type of a tuple)
    nullable: bool        # None is a value (e.g. replan_period: None = plan once)
    default: Any
    spec: Spec


def _kind(hint: Any) -> tuple[type, bool]:
    """(element type, nullable) of a field's type hint: float, float | None, tuple[float, ...]."""
    args = typing.get_args(hint)
    nullable = type(None) in args
    if nullable:
        (hint,) = [a for a in args if a is not type(None)]
    if typing.get_origin(hint) is tuple:
        hint = typing.get_args(hint)[0]
    if hint not in (float, int, bool, str):
        raise TypeError(f"unsupported setting type {hint!r}")
    return hint, nullable


R = TypeVar("R")


def _cached_per_class(f: Callable[[type], R]) -> Callable[[type], R]:
    """functools.cache of a function of a class, typed as such (mypy would otherwise refuse a
    dataclass type as a cache key, taking its unhashable instances for the class)."""
    return cache(f)


@_cached_per_class
def _settings(cls: type) -> tuple[Setting, ...]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if _SPEC not in f.metadata:
            raise TypeError(f"{cls.__name__}.{f.name} is not declared with setting()")
        kind, nullable = _kind(hints[f.name])
        out.append(Setting(f.name, "", kind, nullable, f.default, f.metadata[_SPEC]))
    return tuple(out)


def _type_problem(s: Setting, v: Any) -> str | None:
    if v is None:
        return None if s.nullable else f"{s.name} must not be null"
    if s.spec.items is not None:
        if not (isinstance(v, tuple) and len(v) == s.spec.items):
            return f"{s.name} must be a tuple of {s.spec.items} numbers (got {v!r})"
        return next((p for x in v if (p := _scalar_problem(s, x, v)) is not None), None)
    return _scalar_problem(s, v, v)


def _scalar_problem(s: Setting, x: Any, shown: Any) -> str | None:
    if s.kind is bool:
        return None if isinstance(x, bool) else f"{s.name} must be true or false (got {shown!r})"
    if s.kind is str:
        return None if isinstance(x, str) else f"{s.name} must be a string (got {shown!r})"
    if isinstance(x, bool) or not isinstance(x, (int, float)) or (s.kind is int
                                                                 and not isinstance(x, int)):
        want = "an integer" if s.kind is int else "a number"
        return f"{s.name} must be {want} (got {shown!r})"
    if not math.isfinite(x):
        return f"{s.name} must be finite (got {shown!r})"
    for op, b in s.spec.bounds():
        if not _COMPARE[op](x, b):
            return f"{s.name} must be {op} {b:g} (got {shown!r})"
    return None


T = TypeVar("T", bound="Tree")


class Group:
    """Base of a group of settings: checked when made (every field, then ``check()``)."""

    __slots__ = ()

    def __post_init__(self) -> None:
        problems = self.problems()
        if problems:
            raise ValueError("; ".join(problems))

    def problems(self) -> list[str]:
        """Every problem of this group, one message each (empty if it is valid)."""
        out = [p for s in _settings(type(self))
               if (p := _type_problem(s, getattr(self, s.name))) is not None]
        return out or self.check()

    def check(self) -> list[str]:
        """Conditions across the fields of the group (once each field is valid)."""
        return []


class Tree:
    """Base of a configuration: a frozen dataclass whose fields are Groups."""

    __slots__ = ()

    @classmethod
    def groups(cls) -> dict[str, type[Group]]:
        return _groups(cls)

    @classmethod
    def from_flat(cls: type[T], **values: Any) -> T:
        """The configuration with the named settings set, every other at its default.

        ValueError names every problem of every group; an unknown name is a TypeError."""
        return cls._build(values, {})

    def replace(self: T, **values: Any) -> T:
        """A copy with the named settings changed (flat names, as ``from_flat``)."""
        return type(self)._build(values, {g: getattr(self, g) for g in self.groups()})

    @classmethod
    def _build(cls: type[T], values: dict[str, Any], base: dict[str, Group]) -> T:
        where = settings_of(cls)
        unknown = sorted(set(values) - set(where))
        if unknown:
            raise TypeError(f"{cls.__name__} has no setting {', '.join(map(repr, unknown))}")
        parts: dict[str, Group] = {}
        problems: list[str] = []
        for gname, gcls in cls.groups().items():
            mine = {n: v for n, v in values.items() if where[n].group == gname}
            try:
                if gname not in base:
                    parts[gname] = gcls(**mine)
                else:
                    parts[gname] = dataclasses.replace(base[gname], **mine) if mine else base[gname]  # type: ignore[type-var]
            except ValueError as e:
                problems.append(str(e))
        if problems:
            raise ValueError("; ".join(problems))
        return cls(**parts)

    def flat(self) -> dict[str, Any]:
        """{setting name: value} of every setting."""
        return {n: getattr(getattr(self, s.group), n) for n, s in settings_of(type(self)).items()}


@_cached_per_class
def _groups(cls: type) -> dict[str, type[Group]]:
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        g = hints[f.name]
        if not (isinstance(g, type) and issubclass(g, Group)):
            raise TypeError(f"{cls.__name__}.{f.name} is not a Group")
        out[f.name] = g
    return out


@_cached_per_class
def settings_of(cls: type) -> dict[str, Setting]:
    """{name: Setting} of every setting of a Tree, in declaration order; names are unique across
    the groups (TypeError otherwise), so a flat mapping of names maps onto the tree."""
    out: dict[str, Setting] = {}
    for gname, gcls in _groups(cls).items():
        for s in _settings(gcls):
            if s.name in out:
                raise TypeError(f"{cls.__name__}: setting {s.name!r} is in groups "
                                f"{out[s.name].group!r} and {gname!r}")
            out[s.name] = dataclasses.replace(s, group=gname)
    return out


def _shown(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, tuple):
        return "(" + ", ".join(_shown(x) for x in v) + ")"
    return repr(v).replace("-", "−")


def _allowed(s: Setting) -> str:
    if s.kind is bool:
        return "true, false"
    text = s.spec.bounds_text().replace(">=", "≥").replace("<=", "≤").replace("-", "−")
    if s.kind is int:
        text = "integer" + (" " + text if text else "")
    if s.spec.items is not None:
        text = f"{s.spec.items} numbers" + (", each " + text if text else "")
    if s.nullable:
        text = (text + ", " if text else "") + "or null"
    return text or "–"


def markdown_table(tree: type) -> str:
    """The settings of a Tree as the Markdown table of docs/ (tests/docs/test_config_docs.py checks
    that docs/ holds exactly this; `make config-tables` writes it)."""
    rows = ["| setting | group | default | unit | allowed | meaning |",
            "|---|---|---|---|---|---|"]
    for s in settings_of(tree).values():
        rows.append(f"| `{s.name}` | {s.group} | {_shown(s.default)} | {s.spec.unit or '–'} | "
                    f"{_allowed(s)} | {s.spec.doc} |")
    return "\n".join(rows) + "\n"
