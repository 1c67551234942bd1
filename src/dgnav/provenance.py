"""Which code made a result: the git commit of the dgnav checkout, recorded in run configs and
on the results page."""

from __future__ import annotations

import subprocess
from pathlib import Path


def git_commit(short: bool = False) -> str:
    """HEAD of the git checkout that holds this package (asked in the package's own folder, so the
    caller's working directory does not matter); "unknown" where there is none: no git on the
    machine, or dgnav installed from a wheel or copied without its ``.git``."""
    cmd = ["git", "rev-parse", *(["--short"] if short else []), "HEAD"]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, cwd=Path(__file__).resolve().parent)
    except OSError:  # no git executable
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"
