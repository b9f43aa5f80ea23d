"""benchmarks/atari_frame_budget.py: the bound is the stated formula, bad requests are
refused before any env is built, and the two timed updates start from the same state."""

import json
import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import atari_frame_budget  # noqa: E402
from atari_frame_budget import frame_bound  # noqa: E402


def test_the_bound_is_the_spread_work_or_the_main_thread_and_the_serial_update():
    update = {"gae": 0.5, "trpo": 3.0, "critic": 1.5}
    # 2 cores: all the work spread, (10 + 5) / 2 = 7.5, beats 2 + 3.5 / 2 = 3.75
    assert frame_bound(10.0, 2.0, update, 2) == 7.5
    # 16 cores: the main thread's P and the on-policy part of the update, 2 + 3.5 / 16
    assert frame_bound(10.0, 2.0, update, 16) == 2.0 + 3.5 / 16
    # the critic's epochs only count in the spread work
    assert frame_bound(10.0, 2.0, update | {"critic": 30.0}, 16) == (10 + 33.5) / 16
    with pytest.raises(ValueError, match="frame_bound: cores must be ≥ 1, got 0"):
        frame_bound(10.0, 2.0, update, 0)


@pytest.mark.parametrize("argv, message", [
    (["--rounds", "0"], "--rounds must be ≥ 1, got 0"),
    (["--frames-per-batch", "12"],
     "--frames-per-batch must be a positive multiple of env.num_envs=8, got 12"),
])
def test_bad_requests_are_refused_with_one_line_before_any_env(argv, message, capsys,
                                                               monkeypatch, tmp_path):
    monkeypatch.setattr(atari_frame_budget, "RecipeIteration",
                        lambda *a, **k: pytest.fail("an env was built"))
    with pytest.raises(SystemExit):
        atari_frame_budget.main([*argv, "--out", str(tmp_path)])
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert error == f"atari_frame_budget.py: error: {message}"
    assert not list(tmp_path.iterdir())  # nothing written


def _parameters(it) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in
                      [*it.actor.parameters(), *it.critic.parameters()]])


@pytest.mark.slow  # builds both Breakout backends
def test_both_updates_start_from_one_state_and_the_result_keeps_its_arithmetic(tmp_path):
    result = atari_frame_budget.main(["--rounds", "1", "--frames-per-batch", "64",
                                      "--out", str(tmp_path)])
    assert result["frames_per_batch"] == 64 and result["rounds"] == 1
    saved = json.loads((tmp_path / "atari_frame_budget.json").read_text())
    assert saved == json.loads(json.dumps(result))
    assert str(tmp_path) not in saved["command"]
    (sample,) = result["samples"]
    gym, native = sample["gymnasium"], sample["native"]
    t_gym = gym["collection"]["wall"] + sum(gym["one_thread"].values())
    t_native = native["collection"]["wall"] + sum(native["all_cores"].values())
    assert result["estimates"] == [t_gym / t_native]
    cores = result["cores"]
    bound = frame_bound(native["collection"]["process_cpu"], native["collection"]["main_cpu"],
                        native["one_thread"], cores)
    assert result["median_bound_by_cores"][str(cores)] == t_gym / bound

    # the one-thread and every-core updates start from the same parameters and RNG: with
    # one thread for both, the kept update equals a single update from that state
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(atari_frame_budget.ROOT / "recipes" / "trpo"),
                               version_base=None):
        cfg = compose("config_atari", overrides=["env=breakout_native"])
    twice = atari_frame_budget.RecipeIteration(cfg, 0, 64)
    once = None
    try:
        batch, _ = twice.collect()
        once = atari_frame_budget.RecipeIteration(cfg, 0, 64)  # the same seed and draws
        other, _ = once.collect()
        assert torch.equal(batch["observation"], other["observation"])
        initial, rng = _parameters(once), torch.get_rng_state()
        twice.both_updates(batch, 1, cores_first=False)
        torch.set_rng_state(rng)  # the critic's minibatches: the same draws
        once.update(other, 1)
        assert torch.equal(_parameters(twice), _parameters(once))
        assert not torch.equal(_parameters(once), initial)  # the update did move them
    finally:
        twice.close()
        if once is not None:
            once.close()
