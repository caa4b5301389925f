"""Reading a user's YAML file (scenario or batch) without trusting it.

- Only a regular file is read: a named pipe, a device or a directory is refused before any
  read (so /dev/zero or a FIFO can neither block nor fill memory), and at most MAX_FILE_BYTES.
- UTF-8 only; PyYAML's safe loader (no object construction from tags).
- Before anything is built, one pass over the parser's events bounds the document: nesting
  depth, and the number of values and of scalar characters once every alias is expanded (an
  alias bomb is a few lines that expand to billions of values); a recursive alias and a number
  of absurd length (a 5000-digit integer cannot even be converted) are refused.
- A key written twice in one mapping is an error (PyYAML would keep the last one silently).

Every problem is an InputError ``FILE: FIELD: what is wrong``, or ``FILE: invalid YAML: line L,
column C: ...`` where no field can be named.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.events import (
    AliasEvent,
    CollectionEndEvent,
    CollectionStartEvent,
    MappingStartEvent,
    NodeEvent,
    ScalarEvent,
)

from .errors import InputError

MAX_FILE_BYTES = 2_000_000        # a scenario or batch file larger than this is refused
MAX_DEPTH = 50                    # nested mappings and lists
MAX_NODES = 100_000               # values, once aliases are expanded
MAX_CHARS = 2 * MAX_FILE_BYTES    # scalar characters, once aliases are expanded
MAX_NUMBER_CHARS = 100            # a scalar this long that reads as a number is refused

_Base: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)    # libyaml's parser when installed
_MERGE = "tag:yaml.org,2002:merge"
_NUMBER_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")
_KINDS = {stat.S_IFIFO: "a named pipe", stat.S_IFCHR: "a character device",
          stat.S_IFBLK: "a block device", stat.S_IFSOCK: "a socket"}


class _Problem(Exception):
    """A problem found while reading: field path (None if unknown), message, YAML mark."""

    def __init__(self, where: str | None, message: str, mark: Any = None):
        super().__init__(message)
        self.where, self.message, self.mark = where, message, mark


def _child(path: str, key: Any) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


class _Open:
    """A mapping or list whose events are being read."""

    __slots__ = ("path", "mapping", "key", "index", "want_key", "anchor", "nodes0", "chars0")

    def __init__(self, path: str, mapping: bool, anchor: str | None, nodes0: int, chars0: int):
        self.path, self.mapping, self.anchor = path, mapping, anchor
        self.key, self.index, self.want_key = "?", 0, True
        self.nodes0, self.chars0 = nodes0, chars0

    def next_path(self) -> str:
        if self.mapping:
            return self.path if self.want_key else _child(self.path, self.key)
        return _child(self.path, self.index)

    def advance(self) -> None:
        if self.mapping:
            self.want_key = not self.want_key
        else:
            self.index += 1


def _bound(text: str) -> dict[tuple[int, int], str]:
    """Check depth, expanded size and numbers from the parser's events alone (nothing is built).
    Returns the field path of every mapping, by the (line, column) where it starts."""
    resolver = yaml.resolver.Resolver()
    paths: dict[tuple[int, int], str] = {}
    size: dict[str, tuple[int, int]] = {}     # anchor -> (values, characters) of its node
    stack: list[_Open] = []
    nodes = chars = 0
    for ev in yaml.parse(text, Loader=_Base):
        if isinstance(ev, CollectionEndEvent):
            top = stack.pop()
            if top.anchor is not None:
                size[top.anchor] = (nodes - top.nodes0, chars - top.chars0)
            if stack:
                stack[-1].advance()
            continue
        if not isinstance(ev, NodeEvent):
            continue
        path = stack[-1].next_path() if stack else ""
        if isinstance(ev, AliasEvent):
            if any(o.anchor == ev.anchor for o in stack):
                raise _Problem(path, "recursive YAML alias (it would expand forever)", ev.start_mark)
            n, c = size.get(ev.anchor or "", (1, 0))     # an alias always names its anchor
            nodes, chars = nodes + n, chars + c
        elif isinstance(ev, ScalarEvent):
            nodes, chars = nodes + 1, chars + len(ev.value)
            if ev.anchor is not None:
                size[ev.anchor] = (1, len(ev.value))
            if stack and stack[-1].mapping and stack[-1].want_key:
                stack[-1].key = ev.value
            if len(ev.value) > MAX_NUMBER_CHARS:
                explicit = ev.tag not in (None, "!")
                tag = ev.tag if explicit else resolver.resolve(yaml.ScalarNode, ev.value, ev.implicit)
                if tag in _NUMBER_TAGS:
                    raise _Problem(path, f"a number of {len(ev.value)} characters "
                                   f"(at most {MAX_NUMBER_CHARS})", ev.start_mark)
        elif isinstance(ev, CollectionStartEvent):
            if stack and stack[-1].mapping and stack[-1].want_key:
                stack[-1].key = "?"                  # a key that is a mapping or a list
            nodes += 1
            stack.append(_Open(path, isinstance(ev, MappingStartEvent), ev.anchor, nodes - 1, chars))
            if stack[-1].mapping and ev.start_mark is not None:   # the parser always marks events
                paths[(ev.start_mark.line, ev.start_mark.column)] = path
            if len(stack) > MAX_DEPTH:
                raise _Problem(path, f"nested more than {MAX_DEPTH} levels deep", ev.start_mark)
        if nodes > MAX_NODES:
            raise _Problem(path, f"the document expands to more than {MAX_NODES} values "
                           f"(YAML aliases included)", ev.start_mark)
        if chars > MAX_CHARS:
            raise _Problem(path, f"the document expands to more than {MAX_CHARS} characters "
                           f"(YAML aliases included)", ev.start_mark)
        if stack and not isinstance(ev, CollectionStartEvent):
            stack[-1].advance()
    return paths


class _Loader(_Base):  # type: ignore[valid-type,misc]  # a base chosen at import time
    """The safe loader; a duplicate key is an error naming its field; a value that its
    constructor cannot build (a date such as 2001-13-45) is an error, not a traceback."""

    def __init__(self, stream: str, paths: dict[tuple[int, int], str]):
        super().__init__(stream)
        self.paths = paths

    def construct_object(self, node, deep=False):
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, TypeError, OverflowError) as e:
            raise _Problem(None, str(e), node.start_mark) from None

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            where = self.paths.get((node.start_mark.line, node.start_mark.column), "")
            first: dict[Any, Any] = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE or not isinstance(key_node, yaml.ScalarNode):
                    continue      # merged keys may be overridden; complex keys: the base decides
                key = self.construct_object(key_node)
                try:
                    mark = first.setdefault(key, key_node.start_mark)
                except TypeError:
                    continue
                if mark is not key_node.start_mark:
                    assert mark is not None and key_node.start_mark is not None  # composed nodes have marks
                    raise _Problem(_child(where, key), f"duplicate key (lines {mark.line + 1} and "
                                   f"{key_node.start_mark.line + 1}); the last one would silently win")
        return super().construct_mapping(node, deep=deep)


def read_bytes(p: Path) -> bytes:
    """The bytes of a regular file of at most MAX_FILE_BYTES (InputError otherwise)."""
    try:
        # non-blocking: opening a named pipe must not wait for a writer
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except OSError as e:
        raise InputError(f"{p}: cannot read the file ({e.strerror or e})") from None
    try:
        # what it is, before a file object is made of it (io refuses a directory's descriptor
        # with IsADirectoryError of its own)
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise InputError(f"{p}: is a directory, not a file")
        if not stat.S_ISREG(mode):
            kind = _KINDS.get(stat.S_IFMT(mode), "not a regular file")
            raise InputError(f"{p}: not a regular file ({kind}); give the path of a YAML file")
    except BaseException:
        os.close(fd)
        raise
    with os.fdopen(fd, "rb") as f:
        size = os.fstat(fd).st_size
        if size > MAX_FILE_BYTES:
            raise InputError(f"{p}: file too large ({size} bytes > {MAX_FILE_BYTES})")
        try:
            data = f.read(MAX_FILE_BYTES + 1)
        except OSError as e:
            raise InputError(f"{p}: cannot read the file ({e.strerror or e})") from None
    if len(data) > MAX_FILE_BYTES:
        raise InputError(f"{p}: file too large (more than {MAX_FILE_BYTES} bytes)")
    return data


def read_yaml(path: str | Path) -> Any:
    """The YAML document of a user's file, checked as the module docstring says."""
    p = Path(path)
    data = read_bytes(p)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"{p}: not UTF-8 text (byte {e.start})") from None
    try:
        loader = _Loader(text, _bound(text))
        try:
            doc = loader.get_single_data()
        finally:
            loader.dispose()
        if doc is None and not any(ln.strip() and not ln.lstrip().startswith("#")
                                   for ln in text.splitlines()):
            raise InputError(f"{p}: the file is empty (nothing but blank lines and comments)")
        return doc
    except _Problem as e:
        at = f"line {e.mark.line + 1}, column {e.mark.column + 1}" if e.mark is not None else ""
        if e.where is None:
            raise InputError(f"{p}: invalid YAML: {at}: {e.message}") from None
        raise InputError(f"{p}: {e.where or '(top level)'}: {e.message}" + (f" ({at})" if at else "")) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise InputError(f"{p}: invalid YAML: {where}{problem}") from None
