"""Which code made a result (cosim/provenance.py): the checkout's commit and whether it had
uncommitted changes, in batch.json, each session and `cosim --version`; a resume by other code
says so."""
import json
import shutil
import subprocess

import pytest

import cosim.provenance as P
import tests.batch_helpers as H
from cosim.batch.runner import run_batch
from cosim.cli import main
from tests.conftest import ROOT

needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


def git(d, *args):
    return subprocess.run(["git", "-C", str(d), *args], capture_output=True, text=True, check=True).stdout


@needs_git
def test_a_checkout_gives_its_commit_and_its_changes(tmp_path, monkeypatch):
    repo = tmp_path / "checkout"
    repo.mkdir()
    (repo / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    git(repo, "init", "-q")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "add", "pyproject.toml")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    monkeypatch.setattr(P, "SOURCE_ROOT", repo)
    P.source_revision.cache_clear()
    head = git(repo, "rev-parse", "HEAD").strip()
    assert P.source_revision() == {"git_commit": head, "git_dirty": False}
    assert P.describe() == f"git {head[:12]}"
    (repo / "pyproject.toml").write_text("[project]\nname = 'y'\n")     # a tracked file changed
    P.source_revision.cache_clear()
    assert P.source_revision() == {"git_commit": head, "git_dirty": True}
    assert P.describe().endswith(", with uncommitted changes")
    # not a checkout of the project (no .git, or no pyproject.toml beside the package): nothing
    monkeypatch.setattr(P, "SOURCE_ROOT", tmp_path)
    P.source_revision.cache_clear()
    assert P.source_revision() == {"git_commit": None, "git_dirty": None} and P.describe() == ""
    P.source_revision.cache_clear()


@needs_git
@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="not a git checkout")
def test_batch_json_and_version_name_this_checkout(tmp_path, capsys):
    P.source_revision.cache_clear()
    head = git(ROOT, "rev-parse", "HEAD").strip()
    H.write_base(tmp_path)
    bf = H.write_batch(tmp_path, {"scenario": "base.yaml", "runs": 3, "seed": 1,
                                  "vary": {"traffic.lead.speed": {"uniform": [12, 18]}}})
    out = run_batch(bf, tmp_path / "o", workers=1, run_fn=H.fake_run, progress=False, stop_after=2).out_dir
    meta = json.loads((out / "batch.json").read_text())
    assert meta["git_commit"] == head and isinstance(meta["git_dirty"], bool)
    assert meta["sessions"][0]["git_commit"] == head
    with pytest.raises(SystemExit):
        main(["--version"])
    assert f"(git {head[:12]}" in capsys.readouterr().out
    # resumed by other code: the note says so, the new session records its own commit
    meta["git_commit"] = "0" * 40
    (out / "batch.json").write_text(json.dumps(meta))
    res = run_batch(bf, out, workers=1, run_fn=H.fake_run, progress=False, resume=True)
    assert res.done == 3
    err = capsys.readouterr().err
    assert f"note: {out}: the runs already there were made by git_commit {'0' * 40}, this session " \
           f"runs {head}" in err
    sessions = json.loads((out / "batch.json").read_text())["sessions"]
    assert [s["git_commit"] for s in sessions] == [head, head]
