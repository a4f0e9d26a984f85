"""Shared fixtures: the repository's scenes and the `whitted` command-line program.

The CLI is the one `WHITTED_CLI` names, or else the newest of target/release/whitted and
target/debug/whitted; `.ci/run` names the one its `cargo test` just built.
"""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"
LECTURE = SCENES / "lecture.toml"


def _find_cli():
    named = os.environ.get("WHITTED_CLI")
    if named:
        return pathlib.Path(named)
    built = [ROOT / "target" / p / "whitted" for p in ("release", "debug")]
    built = [p for p in built if p.exists()]
    return max(built, key=lambda p: p.stat().st_mtime) if built else None


@pytest.fixture(scope="session")
def cli():
    """Runs the CLI: cli(*args, cwd=...) -> CompletedProcess (text, not checked)."""
    exe = _find_cli()
    if exe is None or not exe.exists():
        pytest.fail(
            "no whitted CLI: build it (cargo build) or set WHITTED_CLI to its path"
        )

    def run(*args, cwd=None):
        return subprocess.run(
            [str(exe), *map(str, args)],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=300,
        )

    return run
