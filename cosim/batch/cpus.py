"""How many CPUs this process may use: the default number of local workers (docs/formats.md
"The cosim command", `--workers`).

os.cpu_count() counts the machine's cores, not those a job was given: on a cluster's node a
SLURM job of 8 CPUs out of 64 would start 64 workers, and a container limited to 2 CPUs
(`docker run --cpus 2`, a Kubernetes CPU limit) as many workers as its host has cores. The
count here is the process's CPU affinity (SLURM's and taskset's allocation), capped by the CPU
quota of its cgroup (v2 `cpu.max`, v1 `cpu.cfs_quota_us`), rounded down, at least 1.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

CGROUP_ROOT = Path("/sys/fs/cgroup")
PROC_CGROUP = Path("/proc/self/cgroup")


def available_cpus() -> int:
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):       # not Linux
        n = os.cpu_count() or 1
    quota = cgroup_cpu_quota()
    if quota is not None:
        n = min(n, math.floor(quota))
    return max(1, n)


def cgroup_cpu_quota(root: Path = CGROUP_ROOT, proc_cgroup: Path = PROC_CGROUP) -> float | None:
    """CPUs' worth of time the process's cgroup may use (quota / period), None without a
    limit or where cgroups cannot be read."""
    try:
        lines = proc_cgroup.read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        _, controllers, rel = line.split(":", 2) if line.count(":") >= 2 else ("", "", "")
        rel = rel.lstrip("/")
        if controllers == "":                          # cgroup v2, the unified hierarchy
            for d in (root / rel, root):
                limit = _v2(d / "cpu.max")
                if limit is not None:
                    return limit
        elif "cpu" in controllers.split(","):          # cgroup v1, the cpu controller
            for mount in ("cpu", "cpu,cpuacct", "cpuacct,cpu"):
                for d in (root / mount / rel, root / mount):
                    limit = _v1(d)
                    if limit is not None:
                        return limit
    return None


def _v2(path: Path) -> float | None:
    try:
        quota, period = path.read_text().split()[:2]
        return None if quota == "max" else int(quota) / int(period)
    except (OSError, ValueError, ZeroDivisionError):
        return None


def _v1(d: Path) -> float | None:
    try:
        quota = int((d / "cpu.cfs_quota_us").read_text())
        period = int((d / "cpu.cfs_period_us").read_text())
        return None if quota <= 0 else quota / period
    except (OSError, ValueError, ZeroDivisionError):
        return None
