"""The default number of local workers is the CPUs the process may use, not the machine's
(cosim/batch/cpus.py): its affinity, capped by its cgroup's CPU quota."""
import os
import subprocess
import sys

import pytest

from cosim.batch.cpus import available_cpus, cgroup_cpu_quota
from cosim.batch.local_engine import LocalEngine
from tests.conftest import ROOT

linux_only = pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="CPU affinity is Linux's")


@linux_only
def test_a_process_pinned_to_one_cpu_gets_one_worker():
    # as SLURM or taskset pin a job: a real affinity, set before the interpreter starts
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r})\n"
            "from cosim.batch.local_engine import LocalEngine\n"
            "print(LocalEngine().workers)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       preexec_fn=lambda: os.sched_setaffinity(0, {min(os.sched_getaffinity(0))}))
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "1"


def test_affinity_not_the_machine_decides(monkeypatch):
    import cosim.batch.cpus as C
    monkeypatch.setattr(C.os, "sched_getaffinity", lambda pid: {0, 3, 5}, raising=False)
    monkeypatch.setattr(C, "cgroup_cpu_quota", lambda: None)
    assert available_cpus() == 3 and LocalEngine().workers == 3
    assert LocalEngine(workers=7).workers == 7              # --workers wins
    monkeypatch.setattr(C, "cgroup_cpu_quota", lambda: 1.5)  # docker --cpus 1.5
    assert available_cpus() == 1
    monkeypatch.setattr(C, "cgroup_cpu_quota", lambda: 0.2)
    assert available_cpus() == 1                             # at least one


def write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def test_cgroup_v2_quota(tmp_path):
    proc = tmp_path / "cgroup"
    write(proc, "0::/job/step\n")
    assert cgroup_cpu_quota(tmp_path / "fs", proc) is None            # nothing to read
    write(tmp_path / "fs" / "job" / "step" / "cpu.max", "max 100000\n")
    assert cgroup_cpu_quota(tmp_path / "fs", proc) is None            # no limit
    write(tmp_path / "fs" / "job" / "step" / "cpu.max", "250000 100000\n")
    assert cgroup_cpu_quota(tmp_path / "fs", proc) == 2.5
    write(proc, "0::/\n")                                             # a container's own root
    write(tmp_path / "fs" / "cpu.max", "200000 100000\n")
    assert cgroup_cpu_quota(tmp_path / "fs", proc) == 2.0


def test_cgroup_v1_quota(tmp_path):
    proc = tmp_path / "cgroup"
    write(proc, "4:memory:/x\n3:cpu,cpuacct:/docker/abc\n0::/\n")
    d = tmp_path / "fs" / "cpu,cpuacct" / "docker" / "abc"
    write(d / "cpu.cfs_quota_us", "-1\n")
    write(d / "cpu.cfs_period_us", "100000\n")
    assert cgroup_cpu_quota(tmp_path / "fs", proc) is None
    write(d / "cpu.cfs_quota_us", "300000\n")
    assert cgroup_cpu_quota(tmp_path / "fs", proc) == 3.0
    assert cgroup_cpu_quota(tmp_path / "fs", tmp_path / "missing") is None
