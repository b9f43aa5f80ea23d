"""The recipes as Hydra apps, called as a Hydra user calls them: --help, --cfg job, -cn,
--multirun on the joblib and Ray launchers, and the one-line errors with no folder left."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf
from recipe_cli import ROOT, assert_one_line_error, compose, run_in_process

from torchrl_mirror.training import (
    ConfigError,
    available_cores,
    check_added_settings,
    check_types,
)

TRPO = ROOT / "recipes" / "trpo" / "train.py"
TINY = ["preset=sample_efficient", "collector.total_frames=1024", "eval.episodes=2",
        "logger.backend=none"]  # 8 envs: the default's 4,096-frame batches exceed 1,024


def _hydra(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(TRPO), *args], capture_output=True, text=True,
                          timeout=600, cwd=cwd)


@pytest.mark.parametrize("recipe,config,group", [
    ("trpo", "config_atari", "env=breakout_native"), ("trpo", "config_pendulum", "env=pendulum"),
    ("trpo", "config_sample_efficient", "preset=sample_efficient"),
    ("trpo", "config_acrobot", "env=acrobot"), ("reps", "config_atari", "env=breakout"),
    ("reps", "config_pendulum", "env=pendulum"), ("reps", "config_riverswim", "env=riverswim"),
    ("a3c", "config_atari", "env=breakout"), ("a3c", "config_garnet", "env=garnet"),
    ("mdpo", "config_acrobot", "env=acrobot"), ("mdpo", "config_pendulum", "env=pendulum"),
])
def test_each_named_config_is_its_config_group_option(recipe, config, group):
    named = OmegaConf.to_container(compose(recipe, config=config))
    assert named == OmegaConf.to_container(compose(recipe, group))
    assert named != OmegaConf.to_container(compose(recipe))


def test_the_default_cartpole_run_is_the_throughput_one_and_config_fast_still_names_it():
    default = compose("trpo")
    assert OmegaConf.to_container(compose("trpo", config="config_fast")) == (
        OmegaConf.to_container(default))
    assert (default.env.num_envs, default.collector.frames_per_batch) == (128, 4096)
    efficient = compose("trpo", "preset=sample_efficient")
    assert (efficient.env.num_envs, efficient.collector.frames_per_batch) == (8, 1024)
    assert efficient.optim.critic_lr == 0.001 and efficient.env.id == "CartPole-v1"
    # the base values the other env groups build on are the sample-efficient ones
    assert compose("trpo", "env=breakout").optim.critic_lr == 0.001 != default.optim.critic_lr


@pytest.mark.parametrize("recipe,group,expected", [
    ("trpo", "env=breakout_native", "auto"), ("trpo", "env=minatar_breakout", "auto"),
    ("mdpo", "env=minatar_breakout", "auto"), ("trpo", "env=breakout", None),
    ("trpo", "env=cartpole", None), ("mdpo", "env=cartpole", None),
])
def test_the_update_threads_each_env_group_sets(recipe, group, expected):
    assert compose(recipe, group).update_threads == expected


def test_groups_compose_on_one_line():
    cfg = compose("trpo", "env=breakout", "loss.kl_direction=reverse", "preset=fast")
    breakout, fast = compose("trpo", "env=breakout"), compose("trpo", "preset=fast")
    assert cfg.env.id == "ALE/Breakout-v5" and cfg.model.hidden == breakout.model.hidden
    assert cfg.env.num_envs == fast.env.num_envs == 128
    assert cfg.optim.critic_epochs == fast.optim.critic_epochs
    assert cfg.loss.kl_direction == "reverse"


@pytest.mark.parametrize("value,message", [
    ("seed: abc", "seed: must be an integer, got 'abc'"),
    ("total_frames: 1.0e5", "total_frames: must be an integer, got 100000.0"),
    ("normalize: 1", "normalize: must be a boolean, got 1"),
    ("max_kl: yes please", "max_kl: must be a number, got 'yes please'"),
    ("hidden: 64", "hidden: must be a list, got 64"),
])
def test_a_value_of_the_wrong_type_is_named(value, message):
    reference = {"seed": 0, "total_frames": 100, "normalize": True, "max_kl": 0.01,
                 "hidden": [64], "resume": None}
    with pytest.raises(ConfigError) as err:
        check_types(OmegaConf.create({**reference, **OmegaConf.to_container(
            OmegaConf.create(value))}), reference)
    assert str(err.value) == message


@pytest.mark.parametrize("value,message", [
    ("max_kl: .inf", "max_kl: must be a finite number, got inf"),
    ("max_kl: .nan", "max_kl: must be a finite number, got nan"),
    ("resume: -.inf", "resume: must be a finite number, got -inf"),  # null takes any
    ("hidden: [64, .inf]", "hidden: must be a finite number, got [64, inf]"),
    ("extra: .inf", "extra: must be a finite number, got inf"),  # not in the reference
])
def test_no_setting_may_be_infinite_or_nan(value, message):
    reference = {"max_kl": 0.01, "hidden": [64], "resume": None}
    with pytest.raises(ConfigError) as err:
        check_types(OmegaConf.create({**reference, **OmegaConf.to_container(
            OmegaConf.create(value))}), reference)
    assert str(err.value) == message


@pytest.mark.parametrize("recipe,overrides", [
    ("trpo", ["+env.reward_scale=0.5"]),  # read where present (env/acrobot.yaml sets it)
    ("a3c", ["+experiment=dual_averaging"]), ("trpo", ["+hydra.job.chdir=false"]),
    ("trpo", ["optim.max_kl=0.02", "++optim.max_kl=0.03"]),
])
def test_a_plus_override_of_a_setting_some_config_names_passes(recipe, overrides):
    check_added_settings(overrides, ROOT / "recipes" / recipe)


@pytest.mark.parametrize("override,message", [
    ("+optim.maxkl=0.1", "optim.maxkl: not a setting of this recipe (a + override adds a key "
                         "that nothing reads); did you mean optim.max_kl?"),
    ("++model.hiden=[32]", "model.hiden: not a setting of this recipe (a + override adds a "
                           "key that nothing reads); did you mean model.hidden?"),
    ("+zzz=1", "zzz: not a setting of this recipe (a + override adds a key that nothing "
               "reads)"),
])
def test_a_plus_override_of_a_key_nothing_reads_is_named(override, message):
    with pytest.raises(ConfigError) as err:
        check_added_settings([override], ROOT / "recipes" / "trpo")
    assert str(err.value) == message


@pytest.mark.parametrize("recipe,override,message", [
    ("trpo", "optim.critic_lr=inf", "optim.critic_lr: must be a finite number, got inf"),
    ("mdpo", "+optim.maxkl=0.1", "optim.maxkl: not a setting of this recipe (a + override "
                                 "adds a key that nothing reads)"),
    ("reps", "seed=-1", "seed: must be an integer ≥ 0, got -1"),
    ("a3c", "seed=-1", "seed: must be an integer ≥ 0, got -1"),
    ("trpo", "model.hidden=[0]",
     "model.hidden: must be a list of layer widths, integers ≥ 1, got [0]"),
    ("mdpo", "model.critic_hidden=[64,-3]",
     "model.critic_hidden: must be a list of layer widths, integers ≥ 1, got [64, -3]"),
    ("trpo", "eval.episodes=0", "eval.episodes: must be ≥ 1, got 0"),
])
def test_bad_values_the_recipes_took_stop_in_process_with_one_line(tmp_path, recipe,
                                                                   override, message):
    code, stderr = run_in_process(recipe, tmp_path / "run", override)
    if message.endswith("reads)"):  # the hint depends on the recipe's settings
        assert stderr.strip().startswith(f"error: {message}"), stderr
        message = stderr.strip().removeprefix("error: ")
    assert_one_line_error(code, stderr, message, tmp_path / "run")


def test_values_of_the_right_type_pass():
    reference = {"seed": 0, "max_kl": 0.01, "resume": None, "name": "x"}
    check_types(OmegaConf.create({"seed": 3, "max_kl": 1, "resume": "a/b", "name": "y"}),
                reference)  # an integer for a float, anything for null


def test_a_wrong_type_on_the_command_line_stops_in_process_with_one_line(tmp_path):
    code, stderr = run_in_process("reps", tmp_path / "run", "seed=abc")
    assert_one_line_error(code, stderr, "seed: must be an integer, got 'abc'", tmp_path / "run")


@pytest.mark.slow
def test_help_and_cfg_job_with_a_config_name_work_and_write_nothing(tmp_path):
    help_ = _hydra("--help", cwd=tmp_path)
    assert help_.returncode == 0 and help_.stdout.startswith("trpo is powered by Hydra.")
    assert "kl_direction: forward" in help_.stdout
    shown = _hydra("-cn", "config_pendulum", "--cfg", "job", "optim.max_kl=0.02", cwd=tmp_path)
    assert shown.returncode == 0, shown.stderr[-2000:]
    cfg = OmegaConf.create(shown.stdout)
    assert cfg.env.id == "Pendulum-v1" and cfg.optim.max_kl == 0.02
    assert list(tmp_path.iterdir()) == []  # no outputs/ folder


@pytest.mark.slow
@pytest.mark.parametrize("override,message", [
    ("seed=abc", "seed: must be an integer, got 'abc'"),
    ("foo=1", "foo: not a setting of this recipe"),
    ("optim.maxkl=0.1", "optim.maxkl: not a setting of this recipe; did you mean optim.max_kl?"),
    ("optim.max_kl=0", "optim.max_kl: must be > 0, got 0"),
])
def test_a_bad_setting_is_one_line_status_2_and_no_folder(tmp_path, override, message):
    proc = _hydra(f"hydra.run.dir={tmp_path / 'run'}", override, cwd=tmp_path)
    assert_one_line_error(proc.returncode, proc.stderr, message, tmp_path / "run")


@pytest.mark.slow
def test_a_multirun_on_the_joblib_launcher_writes_one_folder_per_job(tmp_path):
    sweep = tmp_path / "sweep"
    proc = _hydra("-m", "seed=0,1", f"hydra.sweep.dir={sweep}", *TINY, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "JoblibLauncher" in OmegaConf.load(sweep / "multirun.yaml").hydra.launcher._target_
    seeds = [OmegaConf.load(sweep / job / "config.yaml").seed for job in ("0", "1")]
    curves = [json.loads((sweep / job / "summary.json").read_text())["eval_curve"]
              for job in ("0", "1")]
    assert seeds == [0, 1] and curves[0] != curves[1]


def _threads(run: Path) -> dict:
    return json.loads((run / "summary.json").read_text())["threads"]


@pytest.mark.slow
@pytest.mark.parametrize("recipe", ["trpo", "mdpo"])
def test_update_threads_auto_follows_how_the_jobs_run_and_a_resume_keeps_its_count(
        tmp_path, recipe):
    """auto: every core alone or one job after another (the basic launcher), the
    collection's threads for parallel jobs (joblib); a resumed job keeps its count.
    threads = cores + 1 tells the two apart on any machine."""
    script, cores = ROOT / "recipes" / recipe / "train.py", available_cores()
    frames = 1024 if recipe == "trpo" else 2048  # one batch: 1,024 (preset) and 2,048
    tiny = [*(TINY[:1] if recipe == "trpo" else []), f"collector.total_frames={2 * frames}",
            f"eval.interval_frames={2 * frames}", "eval.episodes=2", "logger.backend=none",
            "checkpoint.interval=1", f"threads={cores + 1}", "update_threads=auto"]

    def app(*args: str) -> subprocess.CompletedProcess:
        proc = subprocess.run([sys.executable, str(script), *args, *tiny], capture_output=True,
                              text=True, timeout=600, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr[-3000:]
        return proc

    app(f"hydra.run.dir={tmp_path / 'alone'}")
    assert _threads(tmp_path / "alone") == {"collection": cores + 1, "update": cores}
    app("-m", "seed=0,1", f"hydra.sweep.dir={tmp_path / 'joblib'}")
    for job in ("0", "1"):
        assert _threads(tmp_path / "joblib" / job) == {"collection": cores + 1,
                                                       "update": cores + 1}
    app("-m", "seed=0", "hydra/launcher=basic", f"hydra.sweep.dir={tmp_path / 'basic'}")
    assert _threads(tmp_path / "basic" / "0")["update"] == cores
    first = sorted((tmp_path / "joblib" / "0" / "checkpoints").glob("*.pt"))[0]
    resumed = app(f"hydra.run.dir={tmp_path / 'resumed'}", f"checkpoint.resume={first}")
    assert _threads(tmp_path / "resumed")["update"] == cores + 1  # the job's, not auto's
    assert (f"resume: update_threads=auto keeps the checkpoint's run's {cores + 1} update "
            "thread(s)") in resumed.stdout


@pytest.mark.slow
def test_a_multirun_with_a_bad_job_stops_with_its_one_line_and_removes_its_folder(tmp_path):
    sweep = tmp_path / "sweep"
    proc = _hydra("-m", "optim.max_kl=0.01,0", f"hydra.sweep.dir={sweep}", *TINY,
                  cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1] == "error: optim.max_kl: must be > 0, got 0"
    assert not (sweep / "1").exists()


@pytest.mark.slow
def test_the_same_sweep_runs_on_a_local_ray_launcher(tmp_path):
    """hydra/launcher=ray (hydra-ray-launcher) starts a local Ray instance; with
    hydra.launcher.ray.init.address=auto the same command sends the jobs to a cluster."""
    sweep = tmp_path / "sweep"
    proc = _hydra("-m", "hydra/launcher=ray", "seed=0,1", f"hydra.sweep.dir={sweep}", *TINY,
                  cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "RayLauncher" in OmegaConf.load(sweep / "multirun.yaml").hydra.launcher._target_
    seeds = [OmegaConf.load(sweep / job / "config.yaml").seed for job in ("0", "1")]
    curves = [json.loads((sweep / job / "summary.json").read_text())["eval_curve"]
              for job in ("0", "1")]
    assert seeds == [0, 1] and curves[0] != curves[1]


@pytest.fixture(scope="module")
def tiny_trpo_checkpoint(tmp_path_factory) -> Path:
    """A 1,024-frame TRPO run's last checkpoint."""
    run = tmp_path_factory.mktemp("tiny_trpo") / "run"
    code, stderr = run_in_process("trpo", run, *TINY)
    assert code == 0, stderr[-2000:]
    return sorted((run / "checkpoints").glob("*.pt"))[-1]


def test_a_resume_with_other_network_shapes_is_one_line_and_no_folder(tmp_path,
                                                                      tiny_trpo_checkpoint):
    code, stderr = run_in_process("trpo", tmp_path / "run", *TINY, "model.hidden=[32]",
                                  "collector.total_frames=2048",
                                  f"checkpoint.resume={tiny_trpo_checkpoint}")
    assert stderr.startswith("error: checkpoint.resume: the checkpoint's networks do not fit "
                             "this run's ("), stderr
    assert_one_line_error(code, stderr, stderr.strip().removeprefix("error: "), tmp_path / "run")


def test_a_checkpoint_of_another_recipe_or_an_empty_file_is_one_line(tmp_path,
                                                                     tiny_trpo_checkpoint):
    import torch

    from torchrl_mirror.training import save_checkpoint

    state = torch.load(tiny_trpo_checkpoint, weights_only=True)
    state["config"] |= {"workers": 2, "dual_averaging": {}}  # what an A3C run's config has
    foreign = save_checkpoint(tmp_path / "a3c_like.pt", state)
    code, stderr = run_in_process("trpo", tmp_path / "run", *TINY,
                                  "collector.total_frames=2048", f"checkpoint.resume={foreign}")
    assert_one_line_error(code, stderr, "checkpoint.resume: the checkpoint is another recipe's "
                          "(its config has dual_averaging, workers, which this recipe does "
                          "not)", tmp_path / "run")
    (truncated := tmp_path / "truncated.pt").write_bytes(foreign.read_bytes()[:5000])
    code, stderr = run_in_process("trpo", tmp_path / "run", *TINY,
                                  f"checkpoint.resume={truncated}")
    assert stderr.startswith(f"error: checkpoint.resume: {str(truncated)!r} is not a readable "
                             "checkpoint (a truncated or corrupt file: "), stderr
    assert_one_line_error(code, stderr, stderr.strip().removeprefix("error: "), tmp_path / "run")
    (empty := tmp_path / "empty.pt").write_bytes(b"")
    code, stderr = run_in_process("trpo", tmp_path / "run", *TINY, f"checkpoint.resume={empty}")
    assert_one_line_error(code, stderr, f"checkpoint.resume: {str(empty)!r} is not a readable "
                          "checkpoint (the file is empty)", tmp_path / "run")
