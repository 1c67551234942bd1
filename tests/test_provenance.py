"""The commit recorded with a result (:func:`dgnav.provenance.git_commit`)."""

import subprocess
from pathlib import Path

from dgnav import provenance

ROOT = Path(__file__).resolve().parents[1]


def test_the_commit_is_this_checkouts_from_any_working_directory(tmp_path, monkeypatch):
    head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    monkeypatch.chdir(tmp_path)  # not a checkout: the package's own folder is asked
    assert provenance.git_commit() == (head or "unknown")
    assert provenance.git_commit(short=True) == (head[:len(provenance.git_commit(short=True))] or "unknown")


def test_no_git_or_no_checkout_gives_unknown(tmp_path, monkeypatch):
    monkeypatch.setenv("GIT_DIR", str(tmp_path / "no-git"))  # not a git checkout
    assert provenance.git_commit() == "unknown"
    monkeypatch.delenv("GIT_DIR")

    def no_git(*args, **kwargs):
        raise FileNotFoundError("git")

    monkeypatch.setattr(provenance.subprocess, "run", no_git)
    assert provenance.git_commit(short=True) == "unknown"


def test_a_failing_rev_parse_is_unknown_even_when_git_echoes_the_name(monkeypatch):
    # a checkout with no commit yet: git prints "HEAD" on stdout and exits 128
    monkeypatch.setattr(provenance.subprocess, "run",
                        lambda cmd, **kw: subprocess.CompletedProcess(cmd, 128, stdout="HEAD\n", stderr="fatal"))
    assert provenance.git_commit() == "unknown"


def test_a_git_that_cannot_run_is_unknown(monkeypatch):
    def denied(*a, **kw):
        raise PermissionError("git")

    monkeypatch.setattr(provenance.subprocess, "run", denied)
    assert provenance.git_commit() == "unknown"
