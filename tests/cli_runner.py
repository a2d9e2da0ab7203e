"""Runs the command line as a user would: a subprocess from the project root."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``mobile-osf ARGS`` from the project root, with stdin closed (never a terminal);
    ``env`` entries replace the environment's."""
    return subprocess.run(
        [sys.executable, "-m", "mobile_osf.diagrams", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=120,
        env=None if env is None else {**os.environ, **env},
    )
