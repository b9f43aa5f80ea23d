"""A resumed TRPO, MDPO or REPS run is step for step the run that was never stopped: from any
iteration's checkpoint, and after a SIGKILL at any moment, it ends with the same
parameters, optimizer states, evaluation curve and per-iteration records."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from recipe_cli import ROOT, options_first, run_in_process

CARTPOLE = ["env.num_envs=4", "collector.frames_per_batch=256", "eval.interval_frames=256",
            "eval.episodes=3", "eval.max_steps=200", "logger.backend=none",
            "checkpoint.interval=1"]
BREAKOUT = ["--config-name", "config_atari", "env=breakout", "env.num_envs=2",  # gymnasium
            "collector.frames_per_batch=64", "eval.interval_frames=128", "eval.episodes=2",
            "eval.max_steps=200", "logger.backend=none", "checkpoint.interval=1"]
# per-iteration rows in summary.json
RECORDS = {"trpo": "behaviour", "reps": "diagnostics", "mdpo": "behaviour"}
STATE = {"trpo": ("actor", "critic", "critic_optimizer", "mirror_descent"),
         "reps": ("actor", "dual", "mirror_descent", "critic", "critic_optimizer"),
         "mdpo": ("actor", "critic", "critic_optimizer", "mirror_descent")}


def _equal(a, b) -> bool:
    """Exact equality of nested checkpoint entries (tensors bit for bit)."""
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(
            _equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _final(run_dir: Path) -> tuple[dict, dict]:
    last = sorted((run_dir / "checkpoints").glob("*.pt"))[-1]
    return (torch.load(last, weights_only=False),
            json.loads((run_dir / "summary.json").read_text()))


def assert_same_run(recipe: str, uninterrupted: Path, resumed: Path) -> None:
    (want, want_summary), (got, got_summary) = _final(uninterrupted), _final(resumed)
    assert got["frames"] == want["frames"] and got["iteration"] == want["iteration"]
    for key in STATE[recipe]:  # REPS has a critic in loss.form=advantage only
        assert (key in got) == (key in want) and _equal(got.get(key), want.get(key)), key
    assert got_summary["eval_curve"] == want_summary["eval_curve"]
    assert got_summary[RECORDS[recipe]] == want_summary[RECORDS[recipe]]


def _checkpoint(run_dir: Path, iteration: int) -> Path:
    return run_dir / "checkpoints" / f"iteration_{iteration:06d}.pt"


@pytest.mark.parametrize("recipe,overrides,resume_at", [
    ("trpo", [*CARTPOLE, "collector.total_frames=1024"], 2),
    ("mdpo", [*CARTPOLE, "collector.total_frames=1024", "optim.epochs=2"], 2),
    ("reps", [*CARTPOLE, "collector.total_frames=768", "optim.dual_rounds=1",
              "optim.fit_steps=50"], 1),
    ("trpo", [*CARTPOLE, "sampling=vine", "vine.n_states=8", "vine.rollout_length=10",
              "collector.total_frames=800"], 2),
])
def test_a_run_resumed_from_a_checkpoint_ends_as_the_uninterrupted_run(
        tmp_path, recipe, overrides, resume_at):
    code, err = run_in_process(recipe, tmp_path / "full", *overrides)
    assert code == 0, err[-2000:]
    code, err = run_in_process(recipe, tmp_path / "resumed", *overrides,
                               f"checkpoint.resume={_checkpoint(tmp_path / 'full', resume_at)}")
    assert code == 0, err[-2000:]
    assert_same_run(recipe, tmp_path / "full", tmp_path / "resumed")

    # the control: the same checkpoint without its runtime state (as checkpoints before
    # it had) continues with the same networks but new episodes, and the runs part
    legacy = torch.load(_checkpoint(tmp_path / "full", resume_at), weights_only=False)
    legacy["rng"] = legacy.pop("runtime")["rng"]["torch"]
    torch.save(legacy, tmp_path / "legacy.pt")
    code, err = run_in_process(recipe, tmp_path / "legacy", *overrides,
                               f"checkpoint.resume={tmp_path / 'legacy.pt'}")
    assert code == 0, err[-2000:]
    (want, _), (got, _) = _final(tmp_path / "full"), _final(tmp_path / "legacy")
    assert not _equal(got["actor"], want["actor"])


def _cli(recipe: str, run_dir: Path, overrides: list[str]) -> list[str]:
    return [sys.executable, str(ROOT / "recipes" / recipe / "train.py"),
            *options_first(f"hydra.run.dir={run_dir}", *overrides)]


@pytest.mark.slow
@pytest.mark.parametrize("recipe,overrides,iterations,seed", [
    ("trpo", [*CARTPOLE, "collector.total_frames=1536"], 6, 0),
    ("reps", [*CARTPOLE, "collector.total_frames=1280", "optim.dual_rounds=1"], 5, 1),
    ("trpo", [*BREAKOUT, "collector.total_frames=384"], 6, 2),
    ("reps", [*BREAKOUT, "collector.total_frames=320", "optim.fit_steps=20"], 5, 3),
])
def test_a_run_killed_at_a_random_moment_and_resumed_ends_as_the_uninterrupted_run(
        tmp_path, recipe, overrides, iterations, seed):
    full = subprocess.run(_cli(recipe, tmp_path / "full", overrides), capture_output=True,
                          text=True, timeout=600, cwd=ROOT)
    assert full.returncode == 0, full.stderr[-2000:]
    # the victim: SIGKILL once iteration k's checkpoint is on disk, a random moment into
    # iteration k + 1 (mid-collection, mid-update or mid-checkpoint: files are atomic),
    # the moment a fraction of the full run's training time per iteration, so that a fast
    # machine cannot finish the run first
    per_iteration = json.loads((tmp_path / "full" / "summary.json").read_text())[
        "wall_s"] / iterations
    rng = random.Random(seed)
    k = rng.randint(1, iterations - 2)
    victim = subprocess.Popen(_cli(recipe, tmp_path / "victim", overrides),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    try:
        deadline = time.monotonic() + 300
        while not _checkpoint(tmp_path / "victim", k).exists():
            assert victim.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 0.8) * per_iteration)
        os.kill(victim.pid, signal.SIGKILL)
    finally:
        victim.wait(timeout=60)
    assert victim.returncode == -signal.SIGKILL
    assert not _checkpoint(tmp_path / "victim", iterations).exists()  # it did not finish
    resumed = subprocess.run(
        _cli(recipe, tmp_path / "resumed",
             [*overrides, f"checkpoint.resume={tmp_path / 'victim' / 'checkpoints'}"]),
        capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "new episodes" not in resumed.stdout
    summary = json.loads((tmp_path / "resumed" / "summary.json").read_text())
    assert summary["resumed_from"]["iteration"] >= k  # from the victim's last checkpoint
    assert_same_run(recipe, tmp_path / "full", tmp_path / "resumed")
