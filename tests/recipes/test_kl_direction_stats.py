"""recipes/trpo/kl_direction.py's statistics, against the definitions computed by hand."""

from __future__ import annotations

import importlib.util
import itertools
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "kl_direction", Path(__file__).resolve().parents[2] / "recipes" / "trpo" / "kl_direction.py")
kl = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(kl)


def test_the_permutation_p_value_is_the_exact_share_of_relabellings_as_extreme():
    forward, reverse = [0.3, 0.1, 0.4, 0.2, 0.25], [0.5, 0.2, 0.6, 0.45, 0.35]
    pooled = np.array(forward + reverse)
    observed = np.mean(reverse) - np.mean(forward)
    extreme = 0
    labellings = list(itertools.combinations(range(10), 5))
    for chosen in labellings:  # every way to call five of the ten runs "reverse"
        mask = np.zeros(10, bool)
        mask[list(chosen)] = True
        extreme += abs(pooled[mask].mean() - pooled[~mask].mean()) >= abs(observed) - 1e-12
    result = kl.compare(forward, reverse)
    assert result["difference"] == pytest.approx(observed, abs=1e-12)
    assert result["p_value"] == pytest.approx(extreme / len(labellings), abs=1e-12)
    low, high = result["ci95"]
    assert low < observed < high and low > 0  # the reverse runs are all higher here


def test_one_run_per_direction_gives_a_difference_and_no_interval():
    result = kl.compare([1.0], [3.0])
    assert result["difference"] == 2.0 and np.isnan(result["p_value"])


def test_late_action_shares_average_the_last_tenth_of_the_frames():
    behaviour = [{"frames": f, "action_shares": [f / 1000, 1 - f / 1000]}
                 for f in range(100, 1001, 100)]
    # frames > 900 of 1000: only the last row
    assert kl.late_action_shares(behaviour) == pytest.approx([1.0, 0.0])
    assert kl.late_action_shares(behaviour, 0.25) == pytest.approx([0.9, 0.1])  # 800-1000
    assert kl.late_action_shares([{"frames": 5, "action_shares": None}]) is None


def test_the_table_compares_every_quantity_and_every_action():
    runs = [{"direction": d, "final_sampled_return": r, "final_policy_entropy": e,
             "late_action_shares": [s, 1 - s]}
            for d, r, e, s in [("forward", 1.0, 0.5, 0.9), ("forward", 2.0, 0.4, 0.8),
                               ("reverse", 3.0, 0.7, 0.5), ("reverse", 4.0, 0.8, 0.4)]]
    table = kl.comparison_table(runs, ["LEFT", "RIGHT"])
    assert list(table) == ["final sampled return", "final policy entropy (nats)",
                           "share of LEFT, last 10% of frames",
                           "share of RIGHT, last 10% of frames"]
    assert table["final sampled return"]["difference"] == pytest.approx(2.0)
    assert table["share of LEFT, last 10% of frames"]["difference"] == pytest.approx(-0.4)
    markdown = kl.to_markdown(table)
    assert len(markdown.strip().splitlines()) == 2 + 4
    assert "| final sampled return | 1.5 ± 0.5 (2) | 3.5 ± 0.5 (2) | +2 |" in markdown


def test_the_paired_p_value_is_the_exact_share_of_within_seed_swaps_as_extreme():
    import itertools

    forward, reverse = [1.0, 2.0, 0.5, 3.0, 2.5], [1.5, 2.1, 1.5, 2.9, 3.5]
    runs = [{"dir": f"out/{d}_seed{s}", "direction": d, "final_sampled_return": v,
             "final_policy_entropy": 0.5, "late_action_shares": None}
            for d, values in (("forward", forward), ("reverse", reverse))
            for s, v in enumerate(values)]
    row = kl.comparison_table(runs, None)["final sampled return"]
    gaps = np.subtract(reverse, forward)
    observed = abs(gaps.mean())
    flips = [abs(np.mean(gaps * signs)) for signs in itertools.product([1, -1], repeat=5)]
    extreme = sum(f >= observed - 1e-12 for f in flips)
    assert row["n_pairs"] == 5
    assert row["paired_p_value"] == pytest.approx(extreme / 32, abs=1e-12)
    # the independent test ignores the pairing, and here it is far from the paired one
    assert row["p_value"] > 2 * row["paired_p_value"]


def test_only_seeds_with_both_directions_once_are_paired():
    runs = [{"dir": d, "direction": d.split("_")[0], "final_sampled_return": v,
             "final_policy_entropy": 0.5, "late_action_shares": None}
            for d, v in [("forward_seed0", 1.0), ("reverse_seed0", 2.0),
                         ("forward_seed1", 1.0), ("reverse_seed1", 3.0),
                         ("forward_seed2", 1.0),  # no reverse run: unpaired
                         ("reverse_seed3", 4.0), ("reverse_seed3_resumed", 4.5)]]  # twice
    row = kl.comparison_table(runs, None)["final sampled return"]
    assert row["n_pairs"] == 2 and len(row["forward"]) == 3 and len(row["reverse"]) == 4
    # gaps +1 and +2: of the 4 swaps, (+1, +2) and (−1, −2) are as far from 0 as observed
    assert row["paired_p_value"] == 0.5 and "| 0.5 (2) |" in kl.to_markdown({"r": row})


def _analysis(path, runs, final_episodes=32):
    import json

    path.write_text(json.dumps({"final_episodes": final_episodes, "per_run": [
        {"dir": f"outputs/x/{d}_seed{s}{suffix}", "direction": d, "final_sampled_return": r,
         "final_policy_entropy": 0.5, "late_action_shares": [0.5, 0.5]}
        for d, s, suffix, r in runs]}))
    return path


def test_pooled_runs_join_the_comparison_with_their_source(tmp_path):
    earlier = _analysis(tmp_path / "a.json", [("forward", 0, "", 1.0),
                                              ("reverse", 0, "_resumed", 3.0)])
    current = [{"dir": "out/forward_seed3", "direction": "forward", "final_sampled_return": 2.0,
                "final_policy_entropy": 0.5, "late_action_shares": [0.5, 0.5]},
               {"dir": "out/reverse_seed3", "direction": "reverse", "final_sampled_return": 5.0,
                "final_policy_entropy": 0.5, "late_action_shares": [0.5, 0.5]}]
    pooled = kl.pooled_runs([earlier], current, 32)
    assert [r["pooled_from"] for r in pooled] == [str(earlier)] * 2
    table = kl.comparison_table(current + pooled, None)["final sampled return"]
    assert table["forward"] == [2.0, 1.0] and table["reverse"] == [5.0, 3.0]
    assert table["difference"] == pytest.approx(2.5)  # 4.0 - 1.5


def test_pooling_refuses_a_seed_counted_twice_or_other_episode_counts(tmp_path):
    earlier = _analysis(tmp_path / "a.json", [("forward", 1, "_resumed", 1.0)])
    again = _analysis(tmp_path / "b.json", [("forward", 1, "", 2.0)])
    twice = r"b\.json: the forward run of seed 1 is also in .*a\.json"
    with pytest.raises(ValueError, match=twice):
        kl.pooled_runs([earlier, again], [], 32)
    with pytest.raises(ValueError, match="scored on 32 episodes, this analysis on 16"):
        kl.pooled_runs([earlier], [], 16)
    assert len(kl.pooled_runs([earlier], [{"dir": "o/reverse_seed1", "direction": "reverse"}],
                              32)) == 1  # the other direction of the same seed is fine


def test_a_pooled_file_that_pooled_earlier_runs_keeps_their_source(tmp_path):
    import json

    first = _analysis(tmp_path / "a.json", [("forward", 0, "", 1.0)])
    second = tmp_path / "b.json"
    second.write_text(json.dumps({"final_episodes": 32, "per_run": [
        *kl.pooled_runs([first], [], 32),
        {"dir": "o/forward_seed3", "direction": "forward", "final_sampled_return": 2.0}]}))
    sources = [r["pooled_from"] for r in kl.pooled_runs([second], [], 32)]
    assert sources == [str(first), str(second)]


def test_pooling_refuses_runs_of_another_game(tmp_path):
    import json

    other = tmp_path / "invaders.json"
    other.write_text(json.dumps({"final_episodes": 32, "per_run": [
        {"dir": "o/forward_seed0", "direction": "forward", "env": "ALE/SpaceInvaders-v5",
         "late_action_shares": [1 / 6] * 6}]}))
    breakout = [{"dir": "o/forward_seed3", "direction": "forward", "env": "ALE/Breakout-v5",
                 "late_action_shares": [0.25] * 4}]
    with pytest.raises(ValueError, match="on ALE/SpaceInvaders-v5, this analysis on "
                                         "ALE/Breakout-v5"):
        kl.pooled_runs([other], breakout, 32)
    older = _analysis(tmp_path / "old.json", [("forward", 0, "", 1.0)])  # no env, 2 actions
    with pytest.raises(ValueError, match="has 2 actions, this analysis's runs 4"):
        kl.pooled_runs([older], breakout, 32)


def test_the_planned_env_is_the_composed_config_s_so_pooling_checks_it_before_training():
    train = kl.RECIPES["trpo"]
    assert kl.planned_env(train, "config_atari", ["threads=1"]) == "ALE/Breakout-v5"
    assert kl.planned_env(train, "config_atari", ["env.id=ALE/SpaceInvaders-v5"]) == (
        "ALE/SpaceInvaders-v5")
    assert kl.planned_env(train, "no_such_config", []) is None


def _refused_before_training(tmp_path, record: dict) -> str:
    """Run kl_direction.py on config_atari pooled with a file holding ``record``: it must
    stop with status 2 before training or writing anything; its last stderr line."""
    import json
    import subprocess
    import sys

    pooled = tmp_path / "pooled.json"
    pooled.write_text(json.dumps({"final_episodes": 32, "per_run": [record]}))
    proc = subprocess.run([sys.executable, str(kl.TRAIN.with_name("kl_direction.py")),
                           "--config-name", "config_atari", "--seeds", "3", "--out",
                           str(tmp_path / "out"), "--pool-with", str(pooled)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert not (tmp_path / "out").exists()  # nothing trained, nothing written
    return proc.stderr.strip().splitlines()[-1]


def test_the_cli_refuses_another_game_s_runs_before_training(tmp_path):
    line = _refused_before_training(tmp_path, {"dir": "o/forward_seed0", "direction": "forward",
                                               "env": "ALE/SpaceInvaders-v5"})
    assert line.endswith("on ALE/SpaceInvaders-v5, this analysis on ALE/Breakout-v5")


def test_the_cli_refuses_another_backends_runs_before_training(tmp_path):
    """config_atari is the native backend: its runs are not pooled with gymnasium ones
    (their frames differ), unless the command line picks env=breakout."""
    line = _refused_before_training(tmp_path, {"dir": "g/forward_seed0", "direction": "forward",
                                               "env": "ALE/Breakout-v5",
                                               "backend": "gymnasium"})
    assert line.endswith("trained on env.backend=gymnasium, this analysis's runs on ale_vector "
                         "(their frames differ)")
    assert kl.planned_settings(kl.TRAIN, "config_atari", ["env=breakout"]) == {
        "env": "ALE/Breakout-v5", "backend": "gymnasium"}  # the pooling command's choice
