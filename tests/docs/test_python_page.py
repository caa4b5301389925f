"""docs/python.md runs as it is: its Python blocks, in order, in one namespace, from a
directory that has the repository's scenarios (real runs, real files)."""
from __future__ import annotations

import os
import re

from tests.conftest import ROOT

PAGE = ROOT / "docs" / "python.md"
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def test_every_block_of_the_python_page_runs(tmp_path, capsys):
    blocks = BLOCK.findall(PAGE.read_text(encoding="utf-8"))
    assert len(blocks) >= 4
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        namespace: dict = {"__name__": "__main__"}     # as a script run with python
        for i, code in enumerate(blocks):
            exec(compile(code, f"{PAGE}:block {i + 1}", "exec"), namespace)   # noqa: S102
    finally:
        os.chdir(here)
    out = capsys.readouterr().out
    # what the page says each block shows
    assert (tmp_path / "runs" / "py_onc" / "trajectory.pdf").read_bytes().startswith(b"%PDF-")
    assert namespace["res"].done == 8 and len(namespace["res"].table) == 8
    assert "in code: traffic[0].speed: must be >= 0" in out
    assert namespace["summary"]["outcome"] in ("overtake", "no_overtake")
    assert set(namespace["runs"]["fast leader"]) == {True, False}
    assert "traffic.oncoming_car.x" in out and "prcc[success]" in out
    assert (tmp_path / "runs" / "py_script" / "summary.csv").is_file()


def test_a_script_that_starts_a_batch_at_its_top_level_is_told_the_guard(tmp_path):
    import subprocess
    import sys

    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    (tmp_path / "b.yaml").write_text("scenario: scenarios/seed_oncoming_car.yaml\nruns: 2\nseed: 1\n"
                                     "vary: {traffic.lead.speed: {uniform: [12, 18]}}\n")
    script = tmp_path / "study.py"
    script.write_text(f"import sys; sys.path.insert(0, {str(ROOT)!r})\n"
                      "from cosim.batch.runner import run_batch\n"
                      "run_batch('b.yaml', 'runs/b', workers=1, progress=False)\n")
    p = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode != 0
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("cosim.batch.local_engine.WorkerStartError: cannot start a local worker")
    assert f"if {script} starts the batch at its top level, put that code under " \
           f"`if __name__ == \"__main__\":`" in last
