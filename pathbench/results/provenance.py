"""What made a results folder: package versions and the git commit (its manifest)."""

from __future__ import annotations

from pathlib import Path


def package_versions() -> dict[str, str]:
    from importlib import metadata

    out = {}
    for name in (
        "numpy",
        "scipy",
        "casadi",
        "pandas",
        "pyarrow",
        "matplotlib",
        "pyyaml",
        "typer",
        "distributed",
        "numba",
        "llvmlite",
    ):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out


def git_commit() -> str | None:
    import subprocess

    try:
        here = Path(__file__).resolve().parent
        res = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() or None if res.returncode == 0 else None
