"""torchrl_mirror.training.provenance: which code a run ran on."""

import subprocess
from pathlib import Path

import pytest

import torchrl_mirror
from torchrl_mirror.training import code_version

ROOT = Path(__file__).resolve().parents[1]


def test_in_this_checkout_it_is_head_with_dirty_when_tracked_files_differ():
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    assert code_version() == head + ("-dirty" if dirty else "")


def test_outside_a_git_checkout_it_is_the_package_version(tmp_path):
    package = tmp_path / "torchrl_mirror"  # a copy that is in no git work tree
    package.mkdir()
    assert code_version(package) == f"torchrl_mirror=={torchrl_mirror.__version__}"


def test_a_package_inside_another_repository_is_not_given_that_repository_commit(tmp_path):
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    package = tmp_path / "vendored" / "torchrl_mirror"  # not at the work tree's top
    package.mkdir(parents=True)
    assert code_version(package).startswith("torchrl_mirror==")
