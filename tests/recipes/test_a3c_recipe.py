"""recipes/a3c end to end: parallel Hogwild workers that both update the shared model, a
return that rises, a killed worker or Ctrl-C that ends the run cleanly with a checkpoint,
resume, the Ray backend, and one-line errors for bad settings."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from recipe_cli import assert_one_line_error, check_config_error, compose, options_first, recipe

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "recipes" / "a3c" / "train.py"
SMALL = ["eval.episodes=5", "logger.backend=none"]


def command(run_dir: Path, *overrides: str) -> list[str]:
    return [sys.executable, str(SCRIPT),
            *options_first(f"hydra.run.dir={run_dir}", *SMALL, *overrides)]


def run(run_dir: Path, *overrides: str, timeout: int = 300):
    return subprocess.run(command(run_dir, *overrides), capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def summary_of(run_dir: Path) -> dict:
    return json.loads((run_dir / "summary.json").read_text())


def default_sigint() -> None:
    """In the child: SIGINT back to its default. A shell that starts pytest in the
    background (``pytest &``) ignores SIGINT, and children inherit that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_long_run(run_dir: Path) -> tuple[subprocess.Popen, list[int]]:
    """A run far from its budget, returned once its workers have trained 2,000 frames
    (its first periodic checkpoint), however loaded the machine."""
    proc = subprocess.Popen(command(run_dir, "collector.total_frames=10000000",
                                    "eval.interval_frames=1000000",
                                    "checkpoint.interval_frames=2000"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            preexec_fn=default_sigint)
    deadline = time.monotonic() + 180
    while not list((run_dir / "checkpoints").glob("frames_*.pt")):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()  # never left running behind a failed test
            stderr = proc.communicate()[1]
            pytest.fail(f"no first checkpoint within 180 s (status {proc.returncode}): "
                        f"{stderr[-2000:]}")
        time.sleep(0.2)
    pids = json.loads((run_dir / "workers.json").read_text())["pids"]
    assert proc.poll() is None
    return proc, pids


def finish(proc: subprocess.Popen, timeout: float) -> tuple[str, str]:
    """communicate(), killing the run if it does not end in time (no stray trainers)."""
    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise


def written_since(folder: Path, since_ns: int) -> list[Path]:
    """The checkpoints written at or after ``since_ns`` (time.time_ns()), oldest first."""
    return sorted((p for p in folder.glob("frames_*.pt") if p.stat().st_mtime_ns >= since_ns),
                  key=lambda p: p.stat().st_mtime_ns)


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return not Path(f"/proc/{pid}/status").read_text().count("zombie")


SHORT_RUN = ("collector.total_frames=20000", "eval.interval_frames=5000")


def rose(summary: dict) -> bool:
    """The best evaluation beats the initial policy's (frame 0) by more than 50."""
    return summary["best_eval_return"] > summary["eval_curve"][0][1] + 50


@pytest.mark.slow
def test_two_workers_update_the_shared_model_and_the_return_rises(tmp_path):
    proc = run(tmp_path / "run", *SHORT_RUN)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = summary_of(tmp_path / "run")
    assert summary["workers"] == 2 and summary["frames"] >= 20000
    # both trained: 20,000 frames are 250 updates of 16 copies x 5 steps between the two
    assert all(n > 50 for n in summary["updates_per_worker"])
    if not rose(summary):
        # Hogwild's interleaving differs from run to run, so the same seed learns at
        # different speeds: of 43 runs of this command (2026-12-21) the best evaluation
        # was 77-500, but one CI run stayed at the initial policy's 10 throughout. A
        # second seed must then learn; broken learning fails both.
        again = run(tmp_path / "again", "seed=1", *SHORT_RUN)
        assert again.returncode == 0, again.stderr[-2000:]
        retry = summary_of(tmp_path / "again")
        assert rose(retry), (f"seed 0: {summary['eval_curve']}; "
                             f"seed 1: {retry['eval_curve']}")
    assert len(set(json.loads((tmp_path / "run" / "workers.json").read_text())["pids"])) == 2
    ckpt = sorted((tmp_path / "run" / "checkpoints").glob("*.pt"))[-1]
    assert torch.load(ckpt, weights_only=False)["frames"] == summary["frames"]


@pytest.mark.slow
def test_a_killed_worker_ends_the_run_with_its_rank_a_checkpoint_and_status_1(tmp_path):
    proc, pids = start_long_run(tmp_path / "run")
    signalled = time.time_ns()
    os.kill(pids[1], signal.SIGKILL)
    killed = time.monotonic()
    _, stderr = finish(proc, timeout=60)
    assert time.monotonic() - killed < 15  # noticed within seconds, never a hang
    assert proc.returncode == 1
    assert "error: worker 1 failed: killed by signal 9 (SIGKILL)" in stderr
    assert written_since(tmp_path / "run" / "checkpoints", signalled)  # saved on failure
    assert not alive(pids[0])  # the other worker was stopped too


@pytest.mark.slow
def test_ctrl_c_stops_every_worker_and_leaves_a_resumable_checkpoint(tmp_path):
    proc, pids = start_long_run(tmp_path / "a")
    signalled = time.time_ns()
    proc.send_signal(signal.SIGINT)
    _, stderr = finish(proc, timeout=60)
    assert proc.returncode == 130, stderr[-2000:]
    assert "every worker stopped; resume with checkpoint.resume=" in stderr
    assert not any(alive(pid) for pid in pids)
    written = written_since(tmp_path / "a" / "checkpoints", signalled)
    assert written, "Ctrl-C wrote no checkpoint"
    ckpt = written[-1]  # the one Ctrl-C wrote
    saved = torch.load(ckpt, weights_only=False)["frames"]
    assert saved > 0
    resumed = run(tmp_path / "b", f"collector.total_frames={saved + 2000}",
                  f"checkpoint.resume={ckpt}")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    summary = summary_of(tmp_path / "b")
    state = torch.load(ckpt, weights_only=False)
    expected = sum((i + 1) * v.double().sum().item()
                   for i, v in enumerate(state["actor"].values()))
    assert summary["resumed_from"] == {"frames": saved, "updates": sum(state["iterations"]),
                                       "actor_checksum": expected,
                                       "code_version": summary["code_version"]}  # same code
    assert state["code_version"] == summary["code_version"]
    assert summary["frames"] >= saved + 2000
    assert summary["updates"] > sum(state["iterations"])  # it trained on from there


@pytest.mark.slow
def test_the_dual_averaging_variant_trains_with_a_falling_entropy_coefficient(tmp_path):
    proc = run(tmp_path / "run", "variant=dual_averaging", "collector.total_frames=4000",
               "workers=1", "logger.backend=csv", "env.num_envs=4")  # 200 updates
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = summary_of(tmp_path / "run")
    assert summary["algorithm"] == "a3c (dual_averaging)" and summary["updates"] > 100
    # 1/η_k with η_k = 10 k and k the global update count: from 0.1 down to 1/(10 k)
    (coeff,) = summary["entropy_coeff_per_worker"]
    assert coeff == pytest.approx(1 / (10 * summary["updates"]), rel=1e-6)


@pytest.mark.slow
def test_ray_backend_with_two_workers(tmp_path):
    # 6,000 frames at the full rate throughout, evaluated every 2,000: one evaluation after
    # 2,000 frames was not enough (the order in which Ray delivers the two workers' batches
    # varies, and one CI run ended that single evaluation where it began, 10 → 10). Seeds
    # 0-3, measured: best of the three later evaluations 67-389 above the first.
    proc = run(tmp_path / "run", "backend=ray", "workers=2", "collector.total_frames=6000",
               "eval.interval_frames=2000", "eval.episodes=10", "optim.lr_schedule=constant",
               "env.num_envs=4", timeout=400)  # 300 updates
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = summary_of(tmp_path / "run")
    assert summary["backend"] == "ray" and summary["frames"] == 6000
    cfg = compose("a3c", "env.num_envs=4")
    batch = cfg.collector.t_max * cfg.env.num_envs
    assert summary["updates"] == 6000 // batch  # one update per t_max × num_envs frames
    assert len(summary["eval_curve"]) == 4
    assert summary["best_eval_return"] > summary["eval_curve"][0][1] + 30


@pytest.mark.parametrize(
    "override,message",
    [
        ("variant=sync", "variant: one of ['a3c', 'dual_averaging'], got 'sync'"),
        ("workers=0", "workers: must be an integer ≥ 1, got 0"),
        ("optim.name=sgd", "optim.name: one of ('rmsprop', 'adam'), got 'sgd'"),
        ("optim.lr_schedule=cosine",
         "optim.lr_schedule: one of ['constant', 'linear'], got 'cosine'"),
        ("backend=mpi", "backend: hogwild or ray, got 'mpi'"),
        ("loss.entropy_coeff=0", "loss.entropy_coeff: must be > 0, got 0"),
        ("env.id=CartPole-v9",
         "env.id: unknown gymnasium environment 'CartPole-v9'; did you mean one of "
         "['CartPole-v0', 'CartPole-v1', 'phys2d/CartPole-v0', 'phys2d/CartPole-v1']?"),
        ("seed=1.5", "seed: must be an integer ≥ 0, got 1.5"),
        ("dual_averaging.scale=0", "dual_averaging.scale: must be a number > 0, got 0"),
        ("dual_averaging.schedule=cosine", None),  # the schedule's own message, named so
    ],
)
def test_check_config_names_the_bad_setting(override, message):
    error = check_config_error("a3c", override)
    assert error == message if message else error.startswith("dual_averaging.schedule: ")


def test_the_command_line_stops_a_bad_setting_with_one_line_status_2_and_no_run_folder(
        tmp_path):
    proc = run(tmp_path / "run", "workers=0", timeout=120)
    assert_one_line_error(proc.returncode, proc.stderr,
                          "workers: must be an integer ≥ 1, got 0", tmp_path / "run")


@pytest.mark.slow
def test_atari_config_runs_the_reports_pixel_policy(tmp_path):
    proc = run(tmp_path / "run", "--config-name", "config_atari", "collector.total_frames=200",
               "workers=1", "eval.episodes=1", "eval.max_steps=50", timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = summary_of(tmp_path / "run")
    ckpt = torch.load(sorted((tmp_path / "run" / "checkpoints").glob("*.pt"))[-1],
                      weights_only=False)
    actor = ckpt["actor"]
    assert sum(v.numel() for v in actor.values()) == 4096 * 64 + 64 + 64 * 4 + 4  # 262,468
    t_max, num_envs = ckpt["config"]["collector"]["t_max"], ckpt["config"]["env"]["num_envs"]
    assert summary["updates_per_worker"] == [summary["frames"] // (t_max * num_envs)]
    # every parameter of the pixel policy got gradients into the shared RMSProp statistics
    moments = ckpt["actor_optimizer"]["state"]
    assert len(moments) == len(actor)
    assert all(m["square_avg"].abs().sum() > 0 for m in moments.values())


def test_each_experiment_is_the_setting_it_names():
    base = compose("a3c", config="config_garnet")
    high = compose("a3c", "+experiment=a3c_high_entropy", config="config_garnet")
    da = compose("a3c", "+experiment=dual_averaging", config="config_garnet")
    assert compose("a3c", "+experiment=a3c", config="config_garnet") == base
    assert high.variant == "a3c" and high.loss.entropy_coeff == 10 * base.loss.entropy_coeff
    assert da.variant == "dual_averaging" and da.env.id == base.env.id


def test_a3c_sweeps_run_one_job_at_a_time():
    """An A3C job starts its worker processes from the recipe script (its ``__main__``),
    which a joblib worker process cannot pickle: the launcher runs one job at a time."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(SCRIPT.parent), version_base="1.3"):
        cfg = hydra_compose("config", ["workers=1"], return_hydra_config=True)
    assert cfg.hydra.launcher.n_jobs == 1


@pytest.mark.slow
def test_compare_variants_is_one_multirun_of_the_three_experiments(tmp_path):
    out = tmp_path / "variants"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "recipes" / "a3c" / "compare_variants.py"), "--out",
         str(out), "--", "collector.total_frames=1000", "eval.interval_frames=500",
         "eval.episodes=2", "logger.backend=none", "checkpoint.interval_frames=0"],
        capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    from omegaconf import OmegaConf

    sweep = OmegaConf.load(out / "multirun.yaml")
    assert "JoblibLauncher" in sweep.hydra.launcher._target_
    assert sweep.hydra.launcher.n_jobs == 1
    configs = {name: OmegaConf.load(out / name / "config.yaml")
               for name in ("a3c", "a3c_high_entropy", "dual_averaging")}
    assert [c.variant for c in configs.values()] == ["a3c", "a3c", "dual_averaging"]
    assert configs["a3c_high_entropy"].loss.entropy_coeff == 0.1
    record = json.loads((out / "variants.json").read_text())
    assert [r["label"] for r in record["runs"]] == [
        "a3c (β = 0.01)", "a3c (β = 0.1)", "dual averaging (η_k growing)"]
    assert all(0 < r["final"] <= record["rho_star"] + 1e-9 for r in record["runs"])


@pytest.mark.slow
def test_a3c_jobs_run_on_the_ray_launcher(tmp_path):
    """On a Ray worker the recipe is not ``__main__``: it runs from an importable copy,
    so its Hogwild workers can be spawned (importable_recipe)."""
    sweep = tmp_path / "sweep"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "-cn", "config_garnet", "-m", "hydra/launcher=ray",
         "+hydra.launcher.ray.remote.num_cpus=1", f"hydra.sweep.dir={sweep}", "seed=0,1",
         "workers=1", "collector.total_frames=1000", "eval.interval_frames=500",
         "eval.episodes=2", "logger.backend=none", "checkpoint.interval_frames=0"],
        capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summaries = [summary_of(sweep / job) for job in ("0", "1")]
    assert all(s["frames"] >= 1000 and s["workers"] == 1 for s in summaries)
    assert summaries[0]["eval_curve"] != summaries[1]["eval_curve"]



@pytest.mark.parametrize("bad", ["0", "-1", "nan", "inf", "true"])
def test_a_reward_scale_that_is_not_a_finite_positive_number_is_one_line(bad):
    assert check_config_error("a3c", f"env.reward_scale={bad}").startswith(
        "env.reward_scale: must be a finite number > 0, got ")


def test_a_stopped_run_reports_the_frames_of_the_checkpoint_it_wrote(capsys):
    # the workers step until stop() returns: the count is read after it, as the
    # checkpoint's is (Ctrl-C once said 31,760 frames beside a 31,920-frame checkpoint)
    frames = {"n": 31_760}

    def stop():
        frames["n"] = 31_920

    with pytest.raises(SystemExit) as exit_:
        recipe("a3c").end_stopped_run(stop, lambda: f"frames_{frames['n']:010d}.pt",
                                      lambda: frames["n"])
    assert exit_.value.code == 130
    assert capsys.readouterr().err.startswith("interrupted at 31920 frames; every worker "
                                              "stopped; resume with checkpoint.resume="
                                              "frames_0000031920.pt")
