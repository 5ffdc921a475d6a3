"""Results from clean commits: what a run records of the tree that made it, and the committed results'
records (docs/results/*/run.json)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from watermaze_mj.reports.report import provenance, tree_state

ROOT = Path(__file__).resolve().parent.parent
EARLIER = ("paper-fast-5seeds-rl",)
"""Folders made before run.json recorded whether the tree was clean (too long to make again: 72 minutes);
docs/results.md labels each, with the defaults it was made under."""
LABEL = "made before run.json recorded a clean tree"


def _git(cwd, *args):
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout


@pytest.fixture
def repo(tmp_path):
    root = tmp_path / "repo"
    root.mkdir()
    _git(root, "init", "-q")
    _git(root, "config", "user.email", "t@example.org")
    _git(root, "config", "user.name", "t")
    (root / "a.py").write_text("x = 1\n")
    _git(root, "add", "a.py")
    _git(root, "commit", "-qm", "one")
    return root


def test_a_clean_tree_is_clean_and_the_run_s_own_folder_does_not_count(repo):
    head = _git(repo, "rev-parse", "HEAD").strip()
    assert tree_state(root=repo) == {"commit": head, "clean": True}
    out = repo / "docs" / "results" / "run"
    out.mkdir(parents=True)
    (out / "fig6.csv").write_text("method\n")
    assert tree_state(out, root=repo) == {"commit": head, "clean": True}
    state = tree_state(root=repo)
    assert state["clean"] is False and state["changes"] == ["docs/results/run/fig6.csv"]


def test_a_changed_or_an_untracked_file_makes_the_tree_dirty(repo):
    (repo / "a.py").write_text("x = 2\n")
    assert tree_state(root=repo)["clean"] is False
    _git(repo, "checkout", "a.py")
    (repo / "new.py").write_text("y = 1\n")
    state = tree_state(root=repo)
    assert state["clean"] is False and state["changes"] == ["new.py"]


def test_outside_git_nothing_is_claimed(tmp_path):
    assert tree_state(root=tmp_path) == {"commit": None, "clean": None}


def test_a_run_is_clean_only_if_the_tree_was_clean_at_both_ends_on_one_commit(monkeypatch):
    import watermaze_mj.reports.report as report

    end = {"commit": "b" * 40, "clean": True}
    monkeypatch.setattr(report, "tree_state", lambda out=None, root=None: dict(end))
    assert provenance({"commit": "b" * 40, "clean": True}) == end
    moved = provenance({"commit": "a" * 40, "clean": True})
    assert moved["clean"] is False and moved["commit"] == "b" * 40 and "HEAD moved" in moved["changes"][0]
    dirty = provenance({"commit": "b" * 40, "clean": False, "changes": ["x.py"]})
    assert dirty["clean"] is False and dirty["changes"] == ["x.py"]


def _history_available() -> bool:
    try:
        return _git(ROOT, "rev-parse", "--is-shallow-repository").strip() == "false"
    except (OSError, subprocess.CalledProcessError):
        return False


def test_every_committed_result_names_a_clean_commit_of_the_history():
    """Each docs/results folder has a record (run.json, or table1.json for `watermaze table1`): its
    commit is an ancestor of HEAD and its tree was clean (the earlier folders, which predate the record
    of the tree: their commit, and docs/results.md's label)."""
    if not _history_available():
        pytest.skip("no full git history here (an sdist or a shallow clone): the commits cannot be looked up")
    folders = sorted(p for p in (ROOT / "docs" / "results").iterdir() if p.is_dir())
    assert len(folders) >= 8
    text = (ROOT / "docs" / "results.md").read_text()
    for folder in folders:
        path = next((folder / n for n in ("run.json", "table1.json") if (folder / n).exists()), None)
        assert path is not None, f"{folder.name}: no run.json (or table1.json): what made it is not recorded"
        name, run = folder.name, json.loads(path.read_text())
        sha = run.get("commit")
        assert sha and len(sha) == 40, f"{name}: run.json names no commit ({sha!r})"
        assert subprocess.run(["git", "merge-base", "--is-ancestor", sha, "HEAD"], cwd=ROOT).returncode == 0, \
            f"{name}: commit {sha} is not in the history"
        if name in EARLIER:
            assert "clean" not in run, f"{name}: has a record; take it off EARLIER"
            line = next((x for x in text.splitlines() if f"`{name}/`" in x), "")
            assert LABEL in line, f"{name}: docs/results.md does not label it ({LABEL!r})"
        else:
            assert run.get("clean") is True, f"{name}: made by a dirty tree: {run.get('changes')}"
