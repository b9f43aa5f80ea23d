"""recipes/mdpo end to end: it learns, both KL directions run, it resumes, and it rejects
bad settings cleanly."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf
from recipe_cli import (
    assert_one_line_error,
    check_config_error,
    compose,
    options_first,
    run_in_process,
)

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "recipes" / "mdpo" / "train.py"
SMALL = ["eval.episodes=5", "eval.interval_frames=4096", "logger.backend=csv"]


def _summary(run_dir: Path) -> dict:
    return json.loads((run_dir / "summary.json").read_text())


def test_cartpole_return_rises_within_a_small_budget(tmp_path):
    code, err = run_in_process("mdpo", tmp_path / "run", *SMALL, "collector.total_frames=12288")
    assert code == 0, err[-2000:]
    summary = _summary(tmp_path / "run")
    curve = summary["eval_curve"]
    assert curve[0][0] == 0 and summary["frames"] == 12288  # 12 iterations of 1,024
    assert summary["best_eval_return"] > curve[0][1] + 100  # random play scores ~10-20
    assert summary["algorithm"] == "mdpo (forward KL, linear t_k)"
    penalties = [row["penalty"] for row in summary["behaviour"]]
    assert penalties[0] == 1.0 and penalties == sorted(penalties)  # 1/t_k grows
    assert penalties[-1] == pytest.approx(12.0)  # K = 12 iterations: t_K = t_0 / 12
    assert (tmp_path / "run" / "mdpo" / "scalars" / "train" / "penalty.csv").exists()


def test_a_linear_lr_schedule_anneals_both_adam_rates_to_zero_over_the_frames(tmp_path):
    """optim.lr_schedule=linear: after the last of K = 6 iterations both Adam rates are
    lr₀ · (1 − frames / total_frames) = 0, in the final checkpoint's optimizer states."""
    import torch

    code, err = run_in_process("mdpo", tmp_path / "run", "optim.lr_schedule=linear",
                               "collector.total_frames=6144", "eval.interval_frames=6144",
                               "eval.episodes=2", "logger.backend=none",
                               "checkpoint.interval=1")
    assert code == 0, err[-2000:]
    first, *_, last = sorted((tmp_path / "run" / "checkpoints").glob("*.pt"))
    for path, factor in ((first, 5 / 6), (last, 0.0)):
        ckpt = torch.load(path, weights_only=False)
        policy = ckpt["mirror_descent"]["optimizer"]["param_groups"][0]
        critic = ckpt["critic_optimizer"]["param_groups"][0]
        assert policy["lr"] == pytest.approx(0.003 * factor, abs=1e-12)  # CartPole's
        assert critic["lr"] == pytest.approx(0.003 * factor, abs=1e-12)


def test_the_defaults_are_mdpos_schedule_with_the_forward_penalty():
    cfg = compose("mdpo")
    assert cfg.loss.kl_direction == "forward" and cfg.step_size.schedule == "linear"
    assert cfg.optim.lr_schedule == "constant" and cfg.step_size.initial == 1.0
    assert compose("mdpo", "env=acrobot").step_size.initial == 3.0
    assert compose("mdpo", "env=pendulum").optim.lr_schedule == "linear"
    assert compose("mdpo", "env=pendulum").env.id == "Pendulum-v1"
    assert compose("mdpo", config="config_acrobot") == compose("mdpo", "env=acrobot")


@pytest.mark.parametrize("override,message", [
    ("optim.lr=0", "optim.lr: must be > 0, got 0"),
    ("model.scale=wide",
     "model.scale: one of ['state_independent', 'state_dependent'], got 'wide'"),
    ("optim.epochs=0", "optim.epochs: must be > 0, got 0"),
    ("env.normalize=zscore", "env.normalize: one of ['none', 'bounds'], got 'zscore'"),
    ("loss.kl_direction=sideways", "loss.kl_direction: forward or reverse, got 'sideways'"),
    ("step_size.schedule=cosine",
     "step_size.schedule: one of ['linear', 'constant'], got 'cosine'"),
    ("step_size.initial=-1", "step_size.initial: must be > 0, got -1"),
    ("loss.gae_lambda=2", "loss.gae_lambda: must be in [0, 1], got 2"),
    ("optim.lr_schedule=cosine",
     "optim.lr_schedule: one of ['constant', 'linear'], got 'cosine'"),
    ("collector.frames_per_batch=1001",
     "collector.frames_per_batch: must be a positive multiple of env.num_envs=32, got 1001"),
    ("update_threads=-1",
     "update_threads: must be null (as threads), 0 (one per core), auto (0, or null for the "
     "jobs of a parallel --multirun) or an integer ≥ 1, got -1"),
])
def test_check_config_names_the_bad_setting(override, message):
    assert check_config_error("mdpo", override) == message


def test_a_wrong_type_stops_with_one_line_and_no_folder(tmp_path):
    code, stderr = run_in_process("mdpo", tmp_path / "run", "optim.epochs=ten")
    assert_one_line_error(code, stderr, "optim.epochs: must be an integer, got 'ten'",
                          tmp_path / "run")


@pytest.mark.slow
def test_the_command_line_runs_both_directions_as_one_multirun(tmp_path):
    sweep = tmp_path / "sweep"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "-m", "loss.kl_direction=reverse,forward",
         f"hydra.sweep.dir={sweep}", "hydra.sweep.subdir=${loss.kl_direction}",
         *SMALL, "collector.total_frames=8192", "logger.backend=none"],
        capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for direction in ("reverse", "forward"):
        summary = _summary(sweep / direction)
        assert summary["algorithm"] == f"mdpo ({direction} KL, linear t_k)"
        assert summary["best_eval_return"] > summary["eval_curve"][0][1] + 50
    bad = subprocess.run([sys.executable, str(SCRIPT), *options_first(
        f"hydra.run.dir={tmp_path / 'bad'}", "step_size.initial=0")],
        capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert_one_line_error(bad.returncode, bad.stderr, "step_size.initial: must be > 0, got 0",
                          tmp_path / "bad")


def test_pendulum_trains_a_gaussian_policy_with_a_finite_penalized_step(tmp_path):
    """The continuous path: the Gaussian policy's log-std leaves its initial 0 and every
    step's KL is finite and positive (MDPO's Pendulum settings are not tuned yet, so
    this checks the mechanics, not a return)."""
    import torch

    code, err = run_in_process("mdpo", tmp_path / "run", "env=pendulum",
                               "collector.total_frames=4096", "eval.interval_frames=4096",
                               "eval.episodes=2", "logger.backend=none")
    assert code == 0, err[-2000:]
    rows = _summary(tmp_path / "run")["behaviour"]
    assert len(rows) == 2 and all(0 < row["kl"] < float("inf") for row in rows)
    ckpt = torch.load(sorted((tmp_path / "run" / "checkpoints").glob("*.pt"))[-1],
                      weights_only=True)
    log_std = [v for k, v in ckpt["actor"].items() if "scale" in k or "log_std" in k]
    assert log_std and all(not torch.equal(v, torch.zeros_like(v)) for v in log_std)
    assert OmegaConf.load(tmp_path / "run" / "config.yaml").env.id == "Pendulum-v1"


def test_minatar_breakout_runs_on_the_flat_grid_and_resumes_from_its_checkpoint(tmp_path):
    """config_minatar: the 400-input policy trains on MinAtar Breakout, and a run resumed
    from its first checkpoint (the games' state included) continues to the budget."""
    import torch

    small = ["collector.total_frames=8192", "eval.interval_frames=8192", "eval.episodes=2",
             "eval.max_steps=500", "logger.backend=none", "checkpoint.interval=1",
             "update_threads=2"]
    code, err = run_in_process("mdpo", tmp_path / "run", "env=minatar_breakout", *small)
    assert code == 0, err[-2000:]
    summary = _summary(tmp_path / "run")
    assert summary["threads"] == {"collection": 1, "update": 2}  # the update on its own pool
    assert summary["env"] == "MinAtar/Breakout-v1" and summary["frames"] == 8192
    assert all(0 < row["kl"] < float("inf") for row in summary["behaviour"])
    first = sorted((tmp_path / "run" / "checkpoints").glob("*.pt"))[0]
    weight = torch.load(first, weights_only=True)["actor"]
    assert any(tensor.shape[-1] == 400 for tensor in weight.values())  # the flat grid
    code, err = run_in_process("mdpo", tmp_path / "resumed", "env=minatar_breakout", *small,
                               f"checkpoint.resume={first}")
    assert code == 0, err[-2000:]
    resumed = _summary(tmp_path / "resumed")
    assert resumed["resumed_from"]["frames"] == 4096 and resumed["frames"] == 8192
    # the checkpoint names the commit its run started on, and the resume reports it
    assert torch.load(first, weights_only=True)["code_version"] == summary["code_version"]
    assert resumed["resumed_from"]["code_version"] == summary["code_version"]
