"""Running the real `cosim` command in a child process, with its wall time and peak memory."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# `python -m cosim ARGS`, which also writes its peak resident memory (VmHWM of its own address
# space: the high-water mark that getrusage reports would include the forking pytest process)
# to the file named by $COSIM_TEST_PEAK when it exits
_MAIN = """
import atexit, os, sys
def peak():
    with open('/proc/self/status') as f, open(os.environ['COSIM_TEST_PEAK'], 'w') as out:
        out.write(next(ln for ln in f if ln.startswith('VmHWM:')).split()[1])
atexit.register(peak)
from cosim.cli import main
sys.exit(main(sys.argv[1:]))
"""


@dataclass
class Done:
    returncode: int
    stdout: str
    stderr: str
    seconds: float
    peak_mb: float        # the command's peak resident memory (inf if it did not say)
    killed: bool          # it was still running at the timeout and was killed


def run_cosim(args: list, timeout: float = 60.0, **popen) -> Done:
    """Run `cosim ARGS` in a child process; kill it if it runs past `timeout` s."""
    with tempfile.TemporaryDirectory() as tmp:
        peak_file = Path(tmp) / "peak"
        env = {**os.environ, **popen.pop("env", {}), "COSIM_TEST_PEAK": str(peak_file)}
        t0 = time.monotonic()
        p = subprocess.Popen([sys.executable, "-c", _MAIN, *map(str, args)], stdin=subprocess.DEVNULL,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                             cwd=popen.pop("cwd", ROOT), **popen)
        killed = False
        try:
            out, err = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
            killed = True
        seconds = time.monotonic() - t0
        try:
            peak_mb = int(peak_file.read_text()) / 1024
        except (OSError, ValueError):
            peak_mb = float("inf")
        return Done(p.returncode, out, err, seconds, peak_mb, killed)
