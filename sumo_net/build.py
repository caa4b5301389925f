"""Road networks built with SUMO's own netconvert, cached by their parameters.

Two layouts (docs/cosim.md "Networks"; the frame of docs/formats.md "Frame and units"):
- two_way: edge EB (west->east, the ego's lane, centre y = -w/2) and edge WB (east->west, centre
  y = +w/2), declared as each other's <neigh> so SUMO's own vehicles can overtake through the
  opposite lane (opposite-direction driving).
- one_way: edge R with two lanes, spreadType="center": R_0 at y = -w/2 (ego lane), R_1 at y = +w/2.
The road runs from x = 0 to x = length along +x; the edges of the road are y = +-w.
"""
from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from ego.road import RoadGeometry

LAYOUTS = ("two_way", "one_way")

# Edge and lane ids, by layout: (ego-lane edge, ego-lane index, left-lane edge, left-lane index).
EGO_EDGE = {"two_way": "EB", "one_way": "R"}
LEFT_EDGE = {"two_way": "WB", "one_way": "R"}
LEFT_LANE_INDEX = {"two_way": 0, "one_way": 1}


def network_key(road: RoadGeometry) -> str:
    """The cache key of a road's network: its four numbers."""
    text = f"v1|{road.layout}|{road.length:.6f}|{road.lane_width:.6f}|{road.speed_limit:.6f}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cache_dir() -> Path:
    """Where built networks live: $COSIM_CACHE_DIR, else ~/.cache/overtake-cosim/nets."""
    root = os.environ.get("COSIM_CACHE_DIR")
    base = Path(root) if root else Path(os.path.expanduser("~")) / ".cache" / "overtake-cosim"
    return base / "nets"


def netconvert_binary() -> str:
    import sumo  # the eclipse-sumo wheel

    return str(Path(sumo.SUMO_HOME) / "bin" / "netconvert")


def _nodes_xml(spec: RoadGeometry) -> str:
    return (
        "<nodes>\n"
        '  <node id="W" x="0" y="0"/>\n'
        f'  <node id="E" x="{spec.length:.3f}" y="0"/>\n'
        "</nodes>\n"
    )


def _edges_xml(spec: RoadGeometry) -> str:
    common = f'numLanes="{{n}}" speed="{spec.speed_limit:.4f}" width="{spec.lane_width:.4f}"'
    if spec.layout == "two_way":
        one = common.format(n=1)
        return (
            "<edges>\n"
            f'  <edge id="EB" from="W" to="E" {one}><neigh lane="WB_0"/></edge>\n'
            f'  <edge id="WB" from="E" to="W" {one}><neigh lane="EB_0"/></edge>\n'
            "</edges>\n"
        )
    two = common.format(n=2)
    return f'<edges>\n  <edge id="R" from="W" to="E" {two} spreadType="center"/>\n</edges>\n'


_process_cache: list[Path] = []      # the fallback cache of this process, once made


def _fallback_cache(unwritable: Path, e: OSError) -> Path:
    """A temporary network cache for this process, removed at its exit, for when the cache
    directory cannot be written (a read-only home on a cluster's compute node): the run goes on,
    and a note on stderr, once per process, says how to keep the networks."""
    if not _process_cache:
        tmp = Path(tempfile.mkdtemp(prefix="overtake-cosim-nets-"))
        atexit.register(shutil.rmtree, tmp, ignore_errors=True)
        _process_cache.append(tmp)
        print(f"note: the network cache {unwritable} cannot be written ({e.strerror or e}); this "
              f"process builds its networks in {tmp} (removed at exit) instead; set COSIM_CACHE_DIR "
              f"to a writable directory to keep them", file=sys.stderr)
    return _process_cache[0]


def build_network(spec: RoadGeometry, directory: Path | None = None) -> Path:
    """Return the path of the network for `spec`, building it with netconvert if not cached.

    Safe with concurrent batch workers: each builds in a private temp dir and renames the
    finished file into place (os.replace is atomic on one filesystem). Without `directory`,
    the cache is cache_dir(), or a temporary one if that cannot be written (_fallback_cache).
    """
    if spec.layout not in LAYOUTS:
        raise ValueError(f"unknown road layout {spec.layout!r}; expected one of {LAYOUTS}")
    out_dir = directory or (_process_cache[0] if _process_cache else cache_dir())
    target = out_dir / f"{spec.layout}-{network_key(spec)}.net.xml"
    if target.exists():
        return target
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        return _build(spec, out_dir, target)
    except OSError as e:
        # only the cache directory's own failures (not, say, a missing netconvert) fall back
        if directory is not None or _process_cache or not _within(e.filename, out_dir):
            raise
        return build_network(spec, _fallback_cache(out_dir, e))


def _within(filename: str | bytes | os.PathLike | None, directory: Path) -> bool:
    """Whether an OSError's file is `directory` or under it (True if it names none)."""
    if filename is None:
        return True
    path = Path(os.fsdecode(filename))
    return path == directory or directory in path.parents or path in directory.parents


def _build(spec: RoadGeometry, out_dir: Path, target: Path) -> Path:
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=".build-") as tmp:
        tmp_path = Path(tmp)
        (tmp_path / "road.nod.xml").write_text(_nodes_xml(spec))
        (tmp_path / "road.edg.xml").write_text(_edges_xml(spec))
        net = tmp_path / "road.net.xml"
        cmd = [
            netconvert_binary(),
            "-n", str(tmp_path / "road.nod.xml"),
            "-e", str(tmp_path / "road.edg.xml"),
            "--no-turnarounds", "true",
            "--offset.disable-normalization", "true",   # keep x = 0 at the west end
            "-o", str(net),
            "--no-warnings", "true",
        ]
        if spec.layout == "two_way":
            cmd += ["--opposites.guess", "true"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0 or not net.exists():
            raise RuntimeError(f"netconvert failed ({proc.returncode}): {proc.stderr.strip()}")
        os.replace(net, target)
    return target
