"""recipes/trpo end to end: it learns, resumes exactly, and rejects bad settings cleanly."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from recipe_cli import (
    assert_one_line_error,
    check_config_error,
    compose,
    options_first,
    recipe,
    run_in_process,
)

from torchrl_mirror.training import code_version

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "recipes" / "trpo" / "train.py"
SMALL = ["preset=sample_efficient", "eval.episodes=5", "eval.interval_frames=4096",
         "logger.backend=csv"]  # 8 envs, 1,024 frames per batch


def run(run_dir: Path, *overrides: str, timeout: int = 300, small: bool = True):
    return subprocess.run(
        [sys.executable, str(SCRIPT), *options_first(
            f"hydra.run.dir={run_dir}", *(SMALL if small else ()), *overrides)],
        capture_output=True, text=True, timeout=timeout, cwd=ROOT,
    )


def test_cartpole_return_rises_within_a_small_budget(tmp_path):
    code, err = run_in_process("trpo", tmp_path / "run", *SMALL, "collector.total_frames=12288")
    assert code == 0, err[-2000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert set(summary) >= {"algorithm", "env", "frames", "wall_s", "fps", "final_eval_return",
                            "best_eval_return", "eval_curve", "code_version"}
    assert summary["code_version"] == code_version()  # the commit the run trained on
    curve = summary["eval_curve"]
    assert curve[0][0] == 0 and summary["frames"] == 12288
    assert summary["best_eval_return"] > curve[0][1] + 100  # random play scores ~10-20
    assert (tmp_path / "run" / "learning_curve.png").stat().st_size > 5000
    assert (tmp_path / "run" / "trpo" / "scalars" / "eval" / "return.csv").exists()
    assert sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir())[-1] == (
        "iteration_000012.pt"
    )


def test_resume_continues_from_the_checkpoint_with_identical_parameters(tmp_path):
    code, err = run_in_process("trpo", tmp_path / "a", *SMALL, "collector.total_frames=4096",
                               "loss.kl_direction=reverse")
    assert code == 0, err[-2000:]
    ckpt = tmp_path / "a" / "checkpoints" / "iteration_000004.pt"
    printed = io.StringIO()
    code, err = run_in_process("trpo", tmp_path / "b", *SMALL, "collector.total_frames=6144",
                               "loss.kl_direction=reverse", "optim.max_kl=0.001",
                               f"checkpoint.resume={tmp_path / 'a' / 'checkpoints'}",
                               stdout=printed)
    assert code == 0, err[-2000:]
    # the resumed run uses this command line's trust region, and says what changed
    assert "resume: optim.max_kl=0.001 (the checkpoint had 0.01)" in printed.getvalue()
    assert "resume: collector.total_frames=6144 (the checkpoint had 4096)" in printed.getvalue()
    scalars = tmp_path / "b" / "trpo" / "scalars" / "train"
    steps = [int(line.split(",")[0]) for line in
             (scalars / "kl.csv").read_text().splitlines() if line]
    kls, accepted = _csv(scalars / "kl.csv"), _csv(scalars / "accepted.csv")
    after = [k for step, k, a in zip(steps, kls, accepted, strict=True) if step > 4096 and a]
    assert after and all(k <= 0.001 * (1 + 1e-6) for k in after)
    before = _csv(tmp_path / "a" / "trpo" / "scalars" / "train" / "kl.csv")
    assert max(before) > 0.001  # the old bound let steps through that the new one stops
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["frames"] == 6144
    first_curve = json.loads((tmp_path / "a" / "summary.json").read_text())["eval_curve"]
    assert summary["eval_curve"][: len(first_curve)] == first_curve
    assert len(summary["eval_curve"]) > len(first_curve)
    # the resumed actor, right after loading, had exactly the checkpoint's parameters
    a = torch.load(ckpt, weights_only=False)
    expected = sum((i + 1) * v.double().sum().item() for i, v in enumerate(a["actor"].values()))
    assert summary["resumed_from"] == {"frames": 4096, "iteration": 4,
                                       "actor_checksum": expected,
                                       "code_version": a["code_version"]}
    assert a["code_version"] == summary["code_version"] == code_version()  # same checkout
    b = torch.load(tmp_path / "b" / "checkpoints" / "iteration_000006.pt", weights_only=False)
    assert b["frames"] == 6144 and b["iteration"] == 6
    assert b["mirror_descent"]["iteration"] == 6
    assert any(not torch.equal(a["actor"][k], b["actor"][k]) for k in a["actor"])  # it trained


@pytest.mark.parametrize(
    "override,message",
    [
        ("optim.max_kl=0", "optim.max_kl: must be > 0, got 0"),
        ("eval.policy=greedy", "eval.policy: one of ['mode', 'sample'], got 'greedy'"),
        ("env.id=CartPol-v1",
         "env.id: unknown gymnasium environment 'CartPol-v1'; did you mean one of "
         "['CartPole-v0', 'CartPole-v1', 'phys2d/CartPole-v0', 'phys2d/CartPole-v1']?"),
        ("loss.kl_direction=sideways", "loss.kl_direction: forward or reverse, got 'sideways'"),
        ("env.grayscale=color",
         "env.grayscale must be one of ['emulator', 'transform'], got 'color'"),
        ("collector.frames_per_batch=1001",
         "collector.frames_per_batch: must be a positive multiple of env.num_envs=128, got 1001"),
        ("checkpoint.resume=/nonexistent/ckpt.pt",
         "checkpoint.resume: no such file or folder '/nonexistent/ckpt.pt'"),
        ("seed=abc", "seed: must be an integer ≥ 0, got 'abc'"),  # check_types says first
        ("sampling=tree", "sampling: single_path or vine, got 'tree'"),
        ("collector.backend=mpi", "collector.backend: local or ray, got 'mpi'"),
        ("loss.gamma=0", "loss.gamma: must be in (0, 1], got 0"),
        ("env.backend=envpool",
         "env.backend: one of ['gymnasium', 'ale_vector'], got 'envpool'"),
        ("env.backend=ale_vector",
         "env.backend: ale_vector serves ALE ids (ALE/...), got env.id='CartPole-v1'"),
        ("env.emulator_threads=-1",
         "env.emulator_threads must be an integer ≥ 0 (0: one per core but one), got -1"),
        ("update_threads=-1",
         "update_threads: must be null (as threads), 0 (one per core), auto (0, or null for "
         "the jobs of a parallel --multirun) or an integer ≥ 1, got -1"),
        ("update_threads=two",
         "update_threads: must be null (as threads), 0 (one per core), auto (0, or null for "
         "the jobs of a parallel --multirun) or an integer ≥ 1, got 'two'"),
        ("optim.max_kl_schedule=cosine",
         "optim.max_kl_schedule: one of ['constant', 'linear'], got 'cosine'"),
        ("optim.max_kl_schedule=linear",
         "optim.max_kl_final: must be > 0 with max_kl_schedule=linear, got None"),
    ],
)
def test_check_config_names_the_bad_setting(override, message):
    assert check_config_error("trpo", override) == message


@pytest.mark.parametrize(
    "override,message",
    [
        ("foo=1", "foo: not a setting of this recipe"),  # not Hydra's advice to add it
        ("optim.maxkl=0.1",
         "optim.maxkl: not a setting of this recipe; did you mean optim.max_kl?"),
        ("env=cartpol", "env: no option 'cartpol' (options: acrobot, breakout, "
         "breakout_native, cartpole, minatar_breakout, pendulum); did you mean env=cartpole?"),
        ("model.policy=gaussian",
         "model.policy: a gaussian policy cannot serve the discrete action spec OneHot(n=2) "
         "(env.id=CartPole-v1)"),
    ],
)
def test_errors_found_while_composing_or_building_stop_with_one_line(tmp_path, override,
                                                                     message):
    code, stderr = run_in_process("trpo", tmp_path / "run", override)
    assert_one_line_error(code, stderr, message, tmp_path / "run")


def test_corrupt_checkpoint_is_refused(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    code, stderr = run_in_process("trpo", tmp_path / "run", f"checkpoint.resume={bad}")
    assert code == 2 and "is not a readable checkpoint" in stderr
    assert len(stderr.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()


class _Payload:
    """Unpickling this would run code: a checkpoint must never be read that way."""

    def __reduce__(self):
        return (Path.touch, (Path("/nonexistent-dir/unpickled"),))


def test_a_checkpoint_holding_python_objects_is_refused_unread(tmp_path):
    bad = tmp_path / "objects.pt"
    torch.save({"format": "torchrl_mirror.checkpoint/1", "payload": _Payload()}, bad)
    code, stderr = run_in_process("trpo", tmp_path / "run", f"checkpoint.resume={bad}")
    assert_one_line_error(
        code, stderr, f"checkpoint.resume: {str(bad)!r} is not a readable checkpoint (it "
        "holds Python objects, not only tensors and plain data)", tmp_path / "run")


def test_the_command_line_stops_a_bad_setting_with_one_line_status_2_and_no_run_folder(
        tmp_path):
    proc = run(tmp_path / "run", "optim.max_kl=0")
    assert_one_line_error(proc.returncode, proc.stderr, "optim.max_kl: must be > 0, got 0",
                          tmp_path / "run")
    assert proc.stdout == ""


def _csv(path: Path) -> list[float]:
    return [float(line.split(",")[1]) for line in path.read_text().splitlines() if line]


@pytest.mark.slow
def test_pendulum_gaussian_policy_improves(tmp_path):
    proc = run(tmp_path / "run", "--config-name", "config_pendulum",
               "collector.total_frames=30720", "eval.interval_frames=10240", small=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    curve = summary["eval_curve"]
    assert curve[-1][1] > curve[0][1] + 400  # seed 0: -1181 at 0, -143 at 30,720 frames
    scalars = tmp_path / "run" / "trpo" / "scalars" / "train"
    kls, accepted = _csv(scalars / "kl.csv"), _csv(scalars / "accepted.csv")
    assert all(k <= 0.02 * (1 + 1e-6) for k, a in zip(kls, accepted, strict=True) if a)


@pytest.mark.slow
@pytest.mark.parametrize("interleave", [1, 2])
def test_the_native_atari_backend_trains_and_resumes_with_new_episodes(tmp_path, interleave):
    """config_atari (env=breakout_native) by TorchRL's Collector or in two interleaved
    groups (then with the update on every core, config_atari's default): the
    report's policy trains on AtariVectorEnv's frames, and a
    resume from a checkpoint continues the networks and says that the emulators start new
    episodes."""
    tiny = ["env.emulator_threads=1", "env.num_envs=2",
            f"collector.interleave={interleave}", f"update_threads={2 - interleave}",
            "collector.frames_per_batch=64", "eval.interval_frames=128", "eval.episodes=1",
            "eval.max_steps=20", "optim.critic_epochs=1", "logger.backend=none",
            "checkpoint.interval=1"]
    code, err = run_in_process("trpo", tmp_path / "run", "--config-name", "config_atari",
                               *tiny, "collector.total_frames=128")
    assert code == 0, err[-2000:]
    ckpt = tmp_path / "run" / "checkpoints" / "iteration_000001.pt"
    assert sum(v.numel() for v in torch.load(ckpt, weights_only=False)["actor"].values()) \
        == 262_468
    with pytest.warns(UserWarning, match="not an exact resume"):
        code, err = run_in_process("trpo", tmp_path / "resumed", "--config-name",
                                   "config_atari", *tiny, "collector.total_frames=192",
                                   f"checkpoint.resume={ckpt}")
    assert code == 0, err[-2000:]
    summary = json.loads((tmp_path / "resumed" / "summary.json").read_text())
    assert summary["frames"] == 192 and len(summary["behaviour"]) == 3


def test_breakout_native_is_the_reports_setup_on_the_interleaved_native_backend():
    native, report = compose("trpo", "env=breakout_native"), compose("trpo", "env=breakout")
    assert native.env.backend == "ale_vector" and native.collector.interleave == 2
    assert native.update_threads == "auto" and report.update_threads is None
    native.env.backend, native.collector.interleave = "gymnasium", 1
    native.update_threads = None
    assert native == report  # nothing else differs from env=breakout
    recipe("trpo").check_config(compose("trpo", "env=breakout_native"))


def test_interleave_settings_are_checked():
    assert check_config_error("trpo", "collector.interleave=3") == (
        "collector.interleave: must divide env.num_envs=128, got 3")
    assert check_config_error("trpo", "collector.interleave=0") == (
        "collector.interleave: must be an integer ≥ 1, got 0")
    assert check_config_error("trpo", "collector.interleave=2", "sampling=vine") == (
        "collector.interleave: needs collector.backend=local and sampling=single_path")


def test_vine_needs_the_gymnasium_backend():
    assert check_config_error("trpo", "env=breakout", "env.backend=ale_vector",
                              "sampling=vine") == (
        "sampling: vine restores single emulators: it needs env.backend=gymnasium (env=breakout "
        "on Breakout)")


@pytest.mark.slow
def test_atari_config_builds_the_reports_policy_and_steps(tmp_path):
    proc = run(tmp_path / "run", "--config-name", "config_atari", "collector.total_frames=1024",
               "collector.frames_per_batch=512", "env.num_envs=4", "eval.episodes=1",
               "eval.max_steps=20", "optim.critic_epochs=1", timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    ckpt = torch.load(tmp_path / "run" / "checkpoints" / "iteration_000002.pt",
                      weights_only=False)
    assert sum(v.numel() for v in ckpt["actor"].values()) == 262_468
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    for step in summary["behaviour"]:
        assert abs(sum(step["action_shares"]) - 1) < 1e-6 and len(step["action_shares"]) == 4
        assert 0 < step["policy_entropy"] <= torch.log(torch.tensor(4.0)).item() + 1e-6
    scalars = tmp_path / "run" / "trpo" / "scalars" / "train"
    assert all(k <= 0.01 * (1 + 1e-6) for k in _csv(scalars / "kl.csv"))


@pytest.mark.slow
def test_vine_sampling_learns_cartpole(tmp_path):
    proc = run(tmp_path / "run", "sampling=vine", "collector.total_frames=15000",
               "eval.interval_frames=5000", "vine.n_states=64", "vine.rollout_length=30")
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["algorithm"] == "trpo (forward KL, vine)"
    assert summary["best_eval_return"] > summary["eval_curve"][0][1] + 100


@pytest.mark.slow
def test_ray_backend_collects_with_two_workers_and_learns(tmp_path):
    proc = run(tmp_path / "run", "collector.backend=ray", "collector.num_collectors=2",
               "env.num_envs=4", "collector.total_frames=8192", timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["frames"] == 8192
    assert summary["best_eval_return"] > summary["eval_curve"][0][1] + 100


@pytest.mark.slow
def test_kl_direction_script_compares_both_directions(tmp_path):
    out = tmp_path / "kl"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT.with_name("kl_direction.py")), "--seeds", "0",
         "--out", str(out), "--", *SMALL, "collector.total_frames=4096", "update_threads=2"],
        capture_output=True, text=True, timeout=300, cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    sweep = OmegaConf.load(out / "multirun.yaml")  # one Hydra multirun, on joblib
    assert sweep.hydra.launcher._target_.endswith("JoblibLauncher")
    # the jobs share the cores: update_threads=null unless the command line sets it
    assert "update_threads=null" in sweep.hydra.overrides.task
    for job in ("forward_seed0", "reverse_seed0"):
        threads = json.loads((out / job / "summary.json").read_text())["threads"]
        assert threads == {"collection": 1, "update": 2}  # the command line's, later, wins
    result = json.loads((out / "kl_direction.json").read_text())
    assert set(result["by_direction"]) == {"forward", "reverse"}
    for direction in ("forward", "reverse"):
        assert len(result["by_direction"][direction]["final_eval_return"]) == 1
        assert 0 < result["by_direction"][direction]["final_policy_entropy"][0] < 0.7
    assert (out / "kl_direction.png").stat().st_size > 10_000
    compared = result["comparison"]["final sampled return"]  # one seed: no interval
    assert compared["n_forward"] == compared["n_reverse"] == 1
    assert all(r["final_sampled_return"] > 9 for r in result["per_run"])  # 32 episodes
    assert "| final sampled return |" in (out / "kl_direction.md").read_text()
    # a run's latest checkpoint stands in for a missing summary.json
    (out / "forward_seed0" / "summary.json").unlink()
    replot = subprocess.run(
        [sys.executable, str(SCRIPT.with_name("kl_direction.py")), "--plot-only",
         str(out / "forward_seed0"), str(out / "reverse_seed0"), "--out", str(out / "re")],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )
    assert replot.returncode == 0, replot.stderr[-2000:]
    assert (out / "re" / "kl_direction.png").exists()


@pytest.mark.slow
def test_tensorboard_logger_records_every_evaluation(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    proc = run(tmp_path / "run", "collector.total_frames=4096", "eval.interval_frames=2048",
               "logger.backend=tensorboard")
    assert proc.returncode == 0, proc.stderr[-2000:]
    files = list((tmp_path / "run").rglob("events.out.tfevents*"))
    (events,) = [f for f in files if f.parent.name == "trpo"]  # the scalars
    assert any(f.parent.parent.name == "trpo" for f in files)  # add_hparams' own run
    accumulator = EventAccumulator(str(events.parent))
    accumulator.Reload()
    logged = [(e.step, e.value) for e in accumulator.Scalars("eval/return")]
    curve = json.loads((tmp_path / "run" / "summary.json").read_text())["eval_curve"]
    assert [step for step, _ in logged] == [frame for frame, _ in curve]
    assert [round(v, 3) for _, v in logged] == [round(r, 3) for _, r in curve]
    assert "train/kl" in accumulator.Tags()["scalars"]


@pytest.mark.slow
def test_vine_on_breakout_takes_a_step_with_the_reports_policy(tmp_path):
    proc = run(tmp_path / "run", "--config-name", "config_atari", "env=breakout", "sampling=vine",
               "vine.n_states=2", "vine.rollout_length=3", "vine.stride=2",
               "collector.frames_per_batch=8", "collector.total_frames=8", "env.num_envs=8",
               "eval.episodes=1", "eval.max_steps=20", small=False, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["algorithm"] == "trpo (forward KL, vine)"
    assert summary["frames"] == 2 * (2 + 4 * 3)  # trunk + every action's branch


@pytest.mark.parametrize("overrides,message", [
    (("env.id=finite/RiverSwim-6", "env.num_envs=8", "collector.frames_per_batch=1024"),
     "env.stagger_starts: 'finite/RiverSwim-6' is a continuing finite MDP, with no "
     "episodes to stagger"),
    (("env=breakout",), "env.stagger_starts: 'ALE/Breakout-v5' has no time limit to "
                        "stagger by"),
])
def test_staggered_starts_on_an_env_without_episodes_of_fixed_length_is_one_line(
        overrides, message):
    assert check_config_error("trpo", *overrides, "env.stagger_starts=true") == message


@pytest.mark.parametrize("recipe_name", ["trpo", "reps", "mdpo", "a3c"])
@pytest.mark.parametrize("overrides,message", [
    (("env.id=MountainCar-v0", "env.physics=batched"),
     "env.physics=batched serves CartPole-v1, Acrobot-v1 and Pendulum-v1, got "
     "env.id='MountainCar-v0' (use env.physics=gymnasium)"),
    (("env.physics=fast",), "env.physics must be one of ['gymnasium', 'batched', 'auto'], "
     "got 'fast'"),
])
def test_a_bad_physics_setting_is_one_line_in_every_recipe(recipe_name, overrides, message):
    assert check_config_error(recipe_name, *overrides) == message


def test_a_resume_that_changes_the_envs_layout_names_the_override(tmp_path):
    code, err = run_in_process("trpo", tmp_path / "a", *SMALL, "collector.total_frames=1024",
                               "eval.interval_frames=1024")
    assert code == 0, err[-2000:]
    ckpt = tmp_path / "a" / "checkpoints"
    for override, message in [
        ("env.stagger_starts=true", "checkpoint.resume: the checkpoint was trained with "
         "env.stagger_starts=false, this run has env.stagger_starts=true (add "
         "env.stagger_starts=false)"),
        ("env.num_envs=16", "checkpoint.resume: the checkpoint's envs ran 8 copies, this run "
         "has env.num_envs=16 (add env.num_envs=8)"),
    ]:
        code, err = run_in_process("trpo", tmp_path / "b", *SMALL, override,
                                   "collector.total_frames=2048", f"checkpoint.resume={ckpt}")
        assert code != 0 and err.strip().splitlines()[-1] == f"error: {message}"
        assert not (tmp_path / "b").exists()  # nothing half-written


def test_the_linear_max_kl_schedule_sets_each_steps_bound_from_the_frames(tmp_path):
    """optim.max_kl_schedule=linear: iteration k's δ is δ(frames before it / total), logged
    as max_kl, and no accepted step's KL exceeds it."""
    import csv

    code, err = run_in_process(
        "trpo", tmp_path / "run", "env=pendulum", "env.num_envs=16",
        "collector.frames_per_batch=512", "collector.total_frames=2048",
        "eval.interval_frames=2048", "optim.max_kl_schedule=linear", "optim.max_kl_final=0.004",
        "logger.backend=csv")
    assert code == 0, err
    scalars = tmp_path / "run" / "trpo" / "scalars" / "train"

    def column(name):
        with open(scalars / f"{name}.csv") as f:
            return [(int(row[0]), float(row[1])) for row in csv.reader(f)]

    logged = column("max_kl")
    assert [frames for frames, _ in logged] == [512, 1024, 1536, 2048]
    expected = [0.02 + (0.004 - 0.02) * before / 2048 for before in (0, 512, 1024, 1536)]
    assert [bound for _, bound in logged] == pytest.approx(expected, abs=1e-12)
    pairs = zip(column("kl"), logged, strict=True)
    assert all(kl <= bound + 1e-12 for (_, kl), (_, bound) in pairs)
