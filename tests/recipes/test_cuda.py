"""Each recipe for two iterations with device=cuda: every tensor the collector, the
update, the evaluation and the vine create must follow the run's device. Skipped on a
machine without CUDA (this project's CI machine has none)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import torch
from recipe_cli import ROOT, options_first

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device"),
]

CASES = {
    "trpo": ["env.num_envs=8", "collector.frames_per_batch=512", "collector.total_frames=1024"],
    "trpo_vine": ["sampling=vine", "vine.n_states=8", "vine.rollout_length=5",
                  "collector.total_frames=200"],
    "trpo_pendulum": ["--config-name", "config_pendulum", "env.num_envs=8",
                      "collector.frames_per_batch=512", "collector.total_frames=1024"],
    "reps": ["collector.frames_per_batch=512", "collector.total_frames=1024"],
    "reps_riverswim": ["--config-name", "config_riverswim", "collector.total_frames=8192"],
}


@pytest.mark.parametrize("case", list(CASES))
def test_two_iterations_on_cuda(tmp_path, case):
    recipe = case.split("_")[0]
    proc = subprocess.run(
        [sys.executable, str(ROOT / "recipes" / recipe / "train.py"),
         *options_first("device=cuda", f"hydra.run.dir={tmp_path / 'run'}",
                         "eval.episodes=2", "logger.backend=none", *CASES[case])],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert len(summary["eval_curve"]) >= 2
    assert all(r == r for _, r in summary["eval_curve"])  # finite returns, no NaN


@pytest.mark.parametrize("recipe", ["trpo", "reps"])
def test_a_resume_on_cuda_ends_as_the_uninterrupted_run(tmp_path, recipe):
    # the runtime state (carrier, RNGs incl. CUDA's) saved from and loaded onto the GPU
    common = ["device=cuda", "eval.episodes=2", "logger.backend=none", "checkpoint.interval=1",
              "collector.frames_per_batch=256", "collector.total_frames=768",
              "eval.interval_frames=256"]

    def run(folder, *extra):
        proc = subprocess.run(
            [sys.executable, str(ROOT / "recipes" / recipe / "train.py"),
             f"hydra.run.dir={tmp_path / folder}", *common, *extra],
            capture_output=True, text=True, timeout=600, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr[-3000:]
        last = sorted((tmp_path / folder / "checkpoints").glob("*.pt"))[-1]
        return (torch.load(last, weights_only=False)["actor"],
                json.loads((tmp_path / folder / "summary.json").read_text())["eval_curve"])

    full_actor, full_curve = run("full")
    first = tmp_path / "full" / "checkpoints" / "iteration_000001.pt"
    actor, curve = run("resumed", f"checkpoint.resume={first}")
    assert curve == full_curve
    assert all(torch.equal(actor[k], full_actor[k]) for k in full_actor)
