"""The one place of the ljbreak version: the package, pyproject.toml (scikit-build-core
reads it) and CMakeLists.txt (the plugin's info string) take it from here."""

import subprocess
from pathlib import Path

__version__ = "0.1.0"


def full_version():
    """``"0.1.0 (git 1a2b3c4d5e6f)"``: the revision the install was built from, or the checkout's."""
    try:
        from ._build_info import GIT_REVISION
    except ImportError:
        try:
            GIT_REVISION = subprocess.run(
                ["git", "rev-parse", "--short=12", "HEAD"], cwd=Path(__file__).parent,
                capture_output=True, text=True, timeout=10).stdout.strip() or "unknown"
        except (OSError, subprocess.SubprocessError):
            GIT_REVISION = "unknown"
    return f"{__version__} (git {GIT_REVISION})"
