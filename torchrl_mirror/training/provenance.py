r"""Which code a run ran on, for its summary: the git commit of the checkout that holds
``torchrl_mirror`` (``-dirty`` when tracked files differ from it), or the installed
package's version where the package is not in a git checkout.

A result is only as good as the record of the code that produced it: a run's
``summary.json`` carries :func:`code_version` as ``"code_version"``, taken when the run
starts, so a later analysis of the run folder (``recipes/trpo/kl_direction.py
--plot-only``) can say which commit trained it.

Example:
    >>> version = code_version()
    >>> isinstance(version, str) and len(version) > 0
    True
"""

from __future__ import annotations

import os
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

__all__ = ["code_version"]

PACKAGE_ROOT = Path(__file__).resolve().parents[1]  # the torchrl_mirror package folder


def _git(*args: str, cwd: Path) -> str:
    # GIT_OPTIONAL_LOCKS=0: `git status` of runs started side by side takes no index lock
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True,
                          check=True, timeout=5,
                          env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"}).stdout.strip()


def code_version(package_root: Path = PACKAGE_ROOT) -> str:
    """``<commit>`` or ``<commit>-dirty`` when ``package_root`` is in a git work tree
    whose top holds it; otherwise ``torchrl_mirror==<version>``, the installed
    distribution's version, or the package's ``__version__`` where it is not installed."""
    try:
        top = Path(_git("rev-parse", "--show-toplevel", cwd=package_root))
        if (top / package_root.name).resolve() == package_root.resolve():
            head = _git("rev-parse", "HEAD", cwd=top)
            dirty = _git("status", "--porcelain", "--untracked-files=no", cwd=top)
            return head + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        return f"torchrl_mirror=={version('torchrl_mirror')}"
    except PackageNotFoundError:
        from torchrl_mirror import __version__

        return f"torchrl_mirror=={__version__}"
