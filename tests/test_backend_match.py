"""benchmarks/backend_match.py: one direction's runs in two kl_direction analyses."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "backend_match", Path(__file__).resolve().parents[1] / "benchmarks" / "backend_match.py")
bm = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bm)


def _record(folder: str, direction: str, ret: float, entropy: float, shares: list[float],
            env: str = "ALE/Breakout-v5") -> dict:
    return {"dir": folder, "direction": direction, "env": env, "final_sampled_return": ret,
            "final_policy_entropy": entropy, "late_action_shares": shares}


def _analysis(path: Path, records: list[dict], final_episodes: int = 32) -> Path:
    path.write_text(json.dumps({"per_run": records, "final_episodes": final_episodes,
                                "late_fraction": 0.1}))
    return path


def test_the_comparison_is_candidate_minus_reference_over_one_directions_runs(tmp_path):
    ref = _analysis(tmp_path / "ref.json", [
        _record(f"g/forward_seed{i}", "forward", r, e, [0.5, 0.5])
        for i, (r, e) in enumerate([(4.0, 0.9), (5.0, 1.0), (3.0, 0.5), (4.5, 0.8)])
    ] + [_record("g/reverse_seed0", "reverse", 100.0, 0.1, [1.0, 0.0])])  # not compared
    new = _analysis(tmp_path / "new.json", [
        _record(f"n/forward_seed{i}", "forward", r, e, [0.25, 0.75])
        for i, (r, e) in enumerate([(5.0, 1.0), (4.0, 0.7)])])
    result = bm.main(["--reference", str(ref), "--candidate", str(new), "--out",
                      str(tmp_path / "out"), "--action-names", "A", "B"])
    table = result["comparison"]
    row = table["final sampled return"]
    assert row["reference"] == [4.0, 5.0, 3.0, 4.5]  # the reverse run left out
    assert row["difference"] == pytest.approx(4.5 - np.mean([4.0, 5.0, 3.0, 4.5]), abs=1e-12)
    assert row["within_reference_range"] and row["candidate_range"] == [4.0, 5.0]
    shares = table["share of B, last 10% of frames"]
    assert shares["difference"] == pytest.approx(0.25) and not shares["within_reference_range"]
    assert shares["ci95"][0] == pytest.approx(0.25)  # every value equal within each set
    saved = json.loads((tmp_path / "out" / "backend_match.json").read_text())
    assert saved["candidate_runs"] == ["n/forward_seed0", "n/forward_seed1"]
    assert "analysed_at_commit" in saved
    assert "(outside)" in (tmp_path / "out" / "backend_match.md").read_text()


def test_different_final_episode_counts_envs_or_a_run_counted_twice_are_refused(tmp_path, capsys):
    ref = _analysis(tmp_path / "ref.json", [_record("g/forward_seed0", "forward", 1, 1, [1.0])])
    cases = {
        "different numbers of episodes": _analysis(
            tmp_path / "a.json", [_record("n/forward_seed0", "forward", 1, 1, [1.0])], 16),
        "different envs": _analysis(tmp_path / "b.json", [
            _record("n/forward_seed0", "forward", 1, 1, [1.0], env="ALE/Pong-v5")]),
        "counted twice": _analysis(
            tmp_path / "c.json", [_record("g/forward_seed0", "forward", 1, 1, [1.0])]),
        "no forward runs": _analysis(
            tmp_path / "d.json", [_record("n/reverse_seed0", "reverse", 1, 1, [1.0])]),
    }
    for message, candidate in cases.items():
        with pytest.raises(SystemExit):
            bm.main(["--reference", str(ref), "--candidate", str(candidate),
                     "--out", str(tmp_path / "out")])
        assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing written for a refused input
