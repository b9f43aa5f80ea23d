"""recipes/reps end to end: it learns on CartPole, reaches ρ* on RiverSwim with every
iteration's KL within ε, resumes, and rejects bad settings cleanly."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from recipe_cli import (
    assert_one_line_error,
    check_config_error,
    compose,
    options_first,
    run_in_process,
)

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "recipes" / "reps" / "train.py"


def run(run_dir: Path, *overrides: str, timeout: int = 300):
    return subprocess.run(
        [sys.executable, str(SCRIPT),
         *options_first(f"hydra.run.dir={run_dir}", "eval.episodes=5", *overrides)],
        capture_output=True, text=True, timeout=timeout, cwd=ROOT,
    )


def summary_of(run_dir: Path) -> dict:
    return json.loads((run_dir / "summary.json").read_text())


@pytest.mark.slow
def test_the_default_cartpole_run_reaches_475_within_24k_frames_keeping_the_kl_bound(tmp_path):
    # the default: the advantage form with Acrobot's envs and critic, 2,048-frame batches
    proc = run(tmp_path / "run", "collector.total_frames=24576", "eval.interval_frames=4096")
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = summary_of(tmp_path / "run")
    assert summary["frames"] == 24576 and summary["eval_curve"][0][1] < 100
    assert summary["best_eval_return"] >= 475  # seed 0 first reached 475 at 20,480 frames
    assert len(summary["diagnostics"]) == 12
    for row in summary["diagnostics"]:  # the dual in η_P alone still meets the KL bound
        assert 0 < row["kl"] <= row["epsilon"] * 1.1 and row["temperature"] > 0


@pytest.mark.slow
def test_cartpole_return_rises_and_every_iteration_keeps_the_kl_bound(tmp_path):
    # the report's form: the dual's own V over random Fourier features (env=cartpole_bellman)
    proc = run(tmp_path / "run", "env=cartpole_bellman", "collector.total_frames=12288",
               "eval.interval_frames=4096")
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = summary_of(tmp_path / "run")
    assert set(summary) >= {"algorithm", "env", "frames", "wall_s", "fps", "final_eval_return",
                            "best_eval_return", "eval_curve", "diagnostics"}
    assert summary["algorithm"] == "reps" and summary["frames"] == 12288
    assert summary["best_eval_return"] > summary["eval_curve"][0][1] + 100
    diagnostics = summary["diagnostics"]
    assert len(diagnostics) == 3
    for row in diagnostics:  # realised KL against ε, η_P > 0, ESS a fraction
        assert 0 < row["kl"] <= row["epsilon"] * 1.1
        assert row["temperature"] > 0 and 0 < row["ess"] <= 1
    assert (tmp_path / "run" / "reps" / "scalars" / "train" / "kl.csv").exists()
    assert (tmp_path / "run" / "learning_curve.png").stat().st_size > 5000


def test_river_swim_reaches_the_lp_optimum_within_two_percent(tmp_path):
    """ρ* from the LP (HiGHS) and ρ of the saved policy, both computed here from the
    checkpoint's weights and the known model, not read back from the recipe."""
    from tensordict import TensorDict
    from torchrl.data import OneHot

    from torchrl_mirror.exact import FiniteMDP
    from torchrl_mirror.training import configured_actor

    code, err = run_in_process("reps", tmp_path / "run", "--config-name", "config_riverswim",
                               "eval.episodes=5", "collector.total_frames=49152",
                               "logger.backend=none")
    assert code == 0, err[-2000:]
    summary = summary_of(tmp_path / "run")
    mdp = FiniteMDP.river_swim(6)
    rho_star = mdp.solve().rho.item()
    assert summary["optimal_average_reward"] == pytest.approx(rho_star, rel=1e-9)
    cfg = compose("reps", config="config_riverswim")
    actor = configured_actor(cfg, 6, OneHot(2))
    ckpt = sorted((tmp_path / "run" / "checkpoints").glob("*.pt"))[-1]
    actor.load_state_dict(torch.load(ckpt, weights_only=False)["actor"])
    with torch.no_grad():
        logits = actor(TensorDict({"observation": torch.eye(6)}, [6]))["logits"]
    rho_final = mdp.evaluate(torch.softmax(logits.double(), -1)).rho.item()
    assert summary["final_eval_return"] == pytest.approx(rho_final, rel=1e-6)
    assert summary["eval_curve"][0][1] < 0.5 * rho_star  # far from ρ* at the start
    assert rho_final > 0.98 * rho_star  # within 2% of the LP optimum
    assert all(row["kl"] <= row["epsilon"] * 1.1 for row in summary["diagnostics"])


@pytest.mark.slow
def test_resume_continues_from_the_checkpoint(tmp_path):
    common = ("--config-name", "config_riverswim", "logger.backend=none",
              "checkpoint.interval=1")
    first = run(tmp_path / "a", *common, "collector.total_frames=8192")
    assert first.returncode == 0, first.stderr[-2000:]
    second = run(tmp_path / "b", *common, "collector.total_frames=16384",
                 f"checkpoint.resume={tmp_path / 'a' / 'checkpoints'}")
    assert second.returncode == 0, second.stderr[-2000:]
    a, b = summary_of(tmp_path / "a"), summary_of(tmp_path / "b")
    start = torch.load(tmp_path / "a" / "checkpoints" / "iteration_000002.pt",
                       weights_only=False)
    expected = sum((i + 1) * v.double().sum().item()
                   for i, v in enumerate(start["actor"].values()))
    # right after loading, the actor had exactly the checkpoint's parameters
    assert b["resumed_from"] == {"frames": 8192, "iteration": 2, "actor_checksum": expected,
                                 "code_version": a["code_version"]}  # the code before
    assert start["code_version"] == a["code_version"] == b["code_version"]
    assert b["frames"] == 16384
    assert b["eval_curve"][: len(a["eval_curve"])] == a["eval_curve"]
    assert b["diagnostics"][:2] == a["diagnostics"]
    # and it went on from there: the next evaluation is not back at the start
    assert b["eval_curve"][len(a["eval_curve"])][1] > a["eval_curve"][-1][1] - 0.05
    assert a["eval_curve"][-1][1] > a["eval_curve"][0][1] + 0.1
    saved = torch.load(tmp_path / "b" / "checkpoints" / "iteration_000004.pt",
                       weights_only=False)
    assert saved["mirror_descent"]["iteration"] == 4


@pytest.mark.slow
def test_pendulum_advantage_form_return_rises_and_resumes_with_its_critic(tmp_path):
    """config_pendulum (δ = GAE Â, the dual in η_P alone): it swings up within 143k
    frames, every iteration's KL is ε, and a resume restores the critic too."""
    common = ("--config-name", "config_pendulum", "logger.backend=none",
              "eval.interval_frames=71680", "checkpoint.interval=15")
    first = run(tmp_path / "a", *common, "collector.total_frames=61440")
    assert first.returncode == 0, first.stderr[-2000:]
    second = run(tmp_path / "b", *common, "collector.total_frames=143360",
                 f"checkpoint.resume={tmp_path / 'a' / 'checkpoints'}")
    assert second.returncode == 0, second.stderr[-2000:]
    b = summary_of(tmp_path / "b")
    start = torch.load(tmp_path / "a" / "checkpoints" / "iteration_000015.pt",
                       weights_only=False)
    checksum = lambda state: sum((i + 1) * v.double().sum().item()  # noqa: E731
                                 for i, v in enumerate(state.values()))
    assert b["resumed_from"]["critic_checksum"] == checksum(start["critic"])
    assert b["resumed_from"]["actor_checksum"] == checksum(start["actor"])
    assert all(abs(row["kl"] - row["epsilon"]) < 1e-3 for row in b["diagnostics"])
    first_eval, last_eval = b["eval_curve"][0][1], b["eval_curve"][-1][1]
    assert last_eval > first_eval + 500, b["eval_curve"]


@pytest.mark.slow
def test_resume_uses_this_runs_epsilon_not_the_checkpoints(tmp_path):
    common = ("--config-name", "config_riverswim", "logger.backend=none")
    first = run(tmp_path / "a", *common, "collector.total_frames=4096")
    assert first.returncode == 0, first.stderr[-2000:]
    second = run(tmp_path / "b", *common, "collector.total_frames=8192", "loss.epsilon=0.2",
                 f"checkpoint.resume={tmp_path / 'a' / 'checkpoints'}")
    assert second.returncode == 0, second.stderr[-2000:]
    rows = summary_of(tmp_path / "b")["diagnostics"]
    assert rows[0]["epsilon"] == 0.5 and rows[-1]["epsilon"] == pytest.approx(0.2)
    assert rows[-1]["kl"] <= 0.2 * 1.1


@pytest.mark.parametrize(
    "override,message",
    [
        ("loss.epsilon=0", "loss.epsilon: must be > 0, got 0"),
        ("value.kind=tabular", "value.kind: tabular needs a finite/... env (one-hot observations)"),
        ("loss.form=bogus", "loss.form: bellman, returns or advantage, got 'bogus'"),
        ("env=cartpole_bellman loss.form=advantage env.id=finite/RiverSwim-6 value.kind=tabular",
         "value.kind: loss.form=advantage fits V as a critic by regression; use mlp, fourier "
         "or polynomial"),
        ("loss.gae_lambda=1.5", "loss.gae_lambda: must be in [0, 1], got 1.5"),
        ("value.critic_epochs=0", "value.critic_epochs: must be > 0, got 0"),
        ("env.id=finite/RiverSwim",
         "env.id: unknown finite MDP 'finite/RiverSwim'; use finite/RiverSwim-<n> or "
         "finite/Garnet-<states>-<actions>-<branching>-s<seed>"),
        ("env=cartpole_bellman env.id=ALE/Breakout-v5",
         "loss.form: ALE frames need loss.form=advantage (a V of 4096 inputs fitted by the "
         "dual fits each batch exactly); see config_atari"),
        ("loss.next_value=mean", "loss.next_value: sample or state_action_mean, got 'mean'"),
        ("loss.form=returns loss.next_value=state_action_mean",
         "loss.next_value: state_action_mean averages r + γV(s'); it needs loss.form=bellman"),
    ],
)
def test_check_config_names_the_bad_setting(override, message):
    assert check_config_error("reps", *override.split()) == message


def test_the_command_line_stops_a_bad_setting_with_one_line_status_2_and_no_run_folder(
        tmp_path):
    proc = run(tmp_path / "run", "loss.epsilon=0", timeout=120)
    assert_one_line_error(proc.returncode, proc.stderr, "loss.epsilon: must be > 0, got 0",
                          tmp_path / "run")
