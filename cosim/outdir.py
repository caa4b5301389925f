"""Output directories of `cosim run`, `cosim batch` and `cosim report --plot`: one command at a
time in a directory, and --force removes only what cosim itself wrote there.

- `locked(out)`: an exclusive lock (flock) on OUT/.cosim.lock, which holds the PID, for as long
  as the command writes there. A second command is refused at once: "OUT is in use by process
  N" (exit 2). The kernel drops the lock when its process ends, however it ends (kill -9
  included), so the lock left by a dead process is simply taken over.
- The manifest OUT/.cosim-files lists every file cosim writes there, one path (relative to OUT)
  a line, each recorded before the file is written.
- `prepare(out, writes, force)`: an empty directory is taken as it is; a non-empty one only with
  --force, which removes the files of the manifest (in a directory written before manifests
  existed, and marked as cosim's by its batch.json or summary.json: the names cosim writes) and
  nothing else. Where a file cosim did not write stands at a path the command is going to
  write, --force refuses: nothing of the user's is ever lost.
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
from collections.abc import Iterable, Iterator
from pathlib import Path

from .errors import InputError

LOCK = ".cosim.lock"
MANIFEST = ".cosim-files"
RUN_FILES = ("summary.json", "trace.csv", "plans.csv", "traffic.csv", "sumo.log")  # cosim run
PLOT_NAMES = ("trajectory", "inputs", "speeds", "timeline", "spacetime")   # cosim run --plot
FIGURE_FORMATS = ("png", "pdf", "svg")      # --figure-format: raster, or vector for papers
# the files of a directory written before manifests existed, marked by one of MARKERS
MARKERS = ("batch.json", "summary.json")
KNOWN = re.compile(
    r"(runs\.jsonl|runs\.parquet|runs\.csv|summary\.csv|summary\.md|batch\.json|comparison\.csv"
    r"|comparison\.md|summary\.json|trace\.csv|plans\.csv|traffic\.csv|sumo\.log"
    r"|(trajectory|inputs|speeds|timeline)\.png|scenarios/run_\d{5}\.yaml"
    r"|plots/(distributions|success_vs_.+|success_map_.+|compare_drivers_vs_.+)\.png)")
SHOWN = 5                     # paths named in a refusal


def plot_files(fmt: str = "png") -> tuple[str, ...]:
    """The figures of a run directory in format `fmt`."""
    return tuple(f"{name}.{fmt}" for name in PLOT_NAMES)


def _read_pid(fd: int) -> str:
    try:
        return os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return ""


@contextlib.contextmanager
def locked(out: Path) -> Iterator[None]:
    """Hold OUT's lock (creating OUT if needed) for the duration of the block."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: output path exists and is not a directory")
    path = out / LOCK
    try:
        out.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as e:
                pid = _read_pid(fd)
                os.close(fd)
                if e.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                raise InputError(f"{out} is in use by process {pid or '(unknown)'}: another cosim "
                                 f"command is writing there; wait for it to end or choose another "
                                 f"output directory") from None
            # the holder before us removes the file as it lets go: lock the file that is there
            try:
                if os.stat(path).st_ino == os.fstat(fd).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except OSError:               # a full disk: the lock we hold is not left behind
            os.unlink(path)
            os.close(fd)
            raise
    except OSError as e:
        raise InputError(f"{out}: output directory is not writable ({e.strerror or e})") from None
    try:
        yield
    finally:
        try:
            os.unlink(path)
        except OSError:
            pass
        os.close(fd)


class Manifest:
    """OUT/.cosim-files: the files cosim wrote in OUT."""

    def __init__(self, out: Path):
        self.path = Path(out) / MANIFEST

    def entries(self) -> set[str]:
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return set()
        return set(text.splitlines()[:-1] if not text.endswith("\n") else text.splitlines())

    def record(self, names: Iterable[str]) -> None:
        """Add `names` (paths relative to OUT). The first record in a directory written before
        manifests existed also lists that version's files, so that they stay cosim's."""
        if not self.path.exists():
            names = [*sorted(owned(self.path.parent, files_in(self.path.parent))), *names]
        have = self.entries()
        new = [n for n in dict.fromkeys(names) if n not in have]
        if new:
            with open(self.path, "a", encoding="utf-8") as f:
                f.write("".join(n + "\n" for n in new))
                f.flush()
                os.fsync(f.fileno())

    def reset(self) -> None:
        self.path.unlink(missing_ok=True)


def files_in(out: Path) -> list[str]:
    """Every file under OUT (relative POSIX paths, symlinks not followed), lock and manifest aside."""
    found = []
    for root, dirs, files in os.walk(out):
        rel = Path(root).relative_to(out)
        for name in files + [d for d in dirs if os.path.islink(Path(root) / d)]:
            p = (rel / name).as_posix()
            if p not in (LOCK, MANIFEST):
                found.append(p)
    return sorted(found)


def owned(out: Path, present: list[str]) -> set[str]:
    """The files of `present` that cosim wrote."""
    m = Manifest(out)
    if m.path.is_file():
        return m.entries() & set(present)
    if any((out / name).is_file() for name in MARKERS):
        return {p for p in present if KNOWN.fullmatch(p)}
    return set()


def _blocked(out: Path, writes: Iterable[str], mine: set[str]) -> list[str]:
    """Paths the command would write over (or write under) that are not cosim's."""
    bad: dict[str, None] = {}
    for w in writes:
        parts = w.split("/")
        for i in range(1, len(parts)):       # a parent directory that is something else
            parent = "/".join(parts[:i])
            if os.path.lexists(out / parent) and not (out / parent).is_dir():
                bad.setdefault(parent)
        if os.path.lexists(out / w) and w not in mine:
            bad.setdefault(w)
    return list(bad)


def prepare(out: Path, writes: Iterable[str], force: bool, resume: bool = False,
            hint: str = "") -> None:
    """Make the locked directory OUT ready for a command that writes `writes` (relative paths):
    see the module docstring. `resume` keeps everything (a batch goes on where it stopped);
    `hint` ends the message that refuses a non-empty directory."""
    out = Path(out)
    writes = list(writes)
    manifest = Manifest(out)
    present = files_in(out)
    if resume:
        manifest.record(writes)
        return
    if present and not force:
        raise InputError(f"{out}: output directory is not empty (use --force to overwrite it{hint})")
    mine = owned(out, present)
    blocked = _blocked(out, writes, mine)
    if blocked:
        more = f" and {len(blocked) - SHOWN} more" if len(blocked) > SHOWN else ""
        raise InputError(f"{out}: --force would overwrite {', '.join(blocked[:SHOWN])}{more}, which "
                         f"cosim did not write; move them away or choose another output directory")
    for rel in sorted(mine):
        (out / rel).unlink(missing_ok=True)
    for rel in sorted({str(Path(r).parent) for r in mine} - {"."}, key=len, reverse=True):
        with contextlib.suppress(OSError):
            (out / rel).rmdir()            # only if nothing else is left in it
    manifest.reset()
    manifest.record(writes)


def run_dir_name(name: str) -> str:
    """A scenario name as one path component (runs/<name>): path separators and control
    characters become '_', leading dots go (no '..', no hidden directory), at most 200 bytes."""
    safe = re.sub(r"[/\\\x00-\x1f\x7f]+", "_", name).lstrip(".").strip()
    return safe.encode("utf-8")[:200].decode("utf-8", "ignore") or "run"
