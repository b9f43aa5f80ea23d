"""torchrl_mirror.training.provenance: which code a run ran on."""

import subprocess

import torchrl_mirror
from torchrl_mirror.training import code_version


def _git(*args, cwd):
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True,
                          check=True).stdout.strip()


def test_in_a_checkout_it_is_head_and_dirty_once_a_tracked_file_changes(tmp_path):
    package = tmp_path / "torchrl_mirror"  # a checkout whose top holds the package
    package.mkdir()
    (package / "__init__.py").write_text("x = 1\n")
    _git("init", "-q", cwd=tmp_path)
    _git("add", "-A", cwd=tmp_path)
    _git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c", cwd=tmp_path)
    head = _git("rev-parse", "HEAD", cwd=tmp_path)
    assert code_version(package) == head
    (package / "__init__.py").write_text("x = 2\n")
    assert code_version(package) == head + "-dirty"


def test_outside_a_git_checkout_it_is_the_package_version(tmp_path):
    package = tmp_path / "torchrl_mirror"  # a copy that is in no git work tree
    package.mkdir()
    assert code_version(package) == f"torchrl_mirror=={torchrl_mirror.__version__}"


def test_a_package_inside_another_repository_is_not_given_that_repository_commit(tmp_path):
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    package = tmp_path / "vendored" / "torchrl_mirror"  # not at the work tree's top
    package.mkdir(parents=True)
    assert code_version(package).startswith("torchrl_mirror==")


def test_a_checkpoint_names_its_code_the_one_passed_or_the_current_one(tmp_path):
    from torchrl_mirror.training import load_checkpoint, save_checkpoint

    save_checkpoint(tmp_path / "now.pt", {"frames": 1})
    assert load_checkpoint(tmp_path / "now.pt")["code_version"] == code_version()
    save_checkpoint(tmp_path / "given.pt", {"frames": 1, "code_version": "abc123"})
    assert load_checkpoint(tmp_path / "given.pt")["code_version"] == "abc123"  # kept as given
