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
            env: str = "ALE/Breakout-v5", frames: int = 4096) -> dict:
    return {"dir": folder, "direction": direction, "env": env, "frames": frames,
            "final_sampled_return": ret, "final_policy_entropy": entropy,
            "late_action_shares": shares}


def _analysis(path: Path, records: list[dict], final_episodes: int = 32,
              late_fraction: float = 0.1) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"per_run": records, "final_episodes": final_episodes,
                                "late_fraction": late_fraction}))
    return path


def test_the_comparison_is_candidate_minus_reference_over_one_directions_runs(tmp_path):
    ref = _analysis(tmp_path / "gym" / "kl_direction.json", [
        _record(f"g/forward_seed{i}", "forward", r, e, [0.5, 0.5])
        for i, (r, e) in enumerate([(4.0, 0.9), (5.0, 1.0), (3.0, 0.5), (4.5, 0.8)])
    ] + [_record("g/reverse_seed0", "reverse", 100.0, 0.1, [1.0, 0.0])])  # not compared
    new = _analysis(tmp_path / "native" / "kl_direction.json", [
        _record(f"n/forward_seed{i}", "forward", r, e, [0.25, 0.75])
        for i, (r, e) in enumerate([(5.0, 1.0), (4.0, 0.7)])])
    result = bm.main(["--reference", str(ref), "--candidate", str(new), "--out",
                      str(tmp_path / "out"), "--action-names", "A", "B"])
    assert result["names"] == ["gym", "native"]  # the files' folders by default
    table = result["comparison"]
    row = table["final sampled return"]
    assert row["reference"] == [4.0, 5.0, 3.0, 4.5]  # the reverse run left out
    assert row["difference"] == pytest.approx(4.5 - np.mean([4.0, 5.0, 3.0, 4.5]), abs=1e-12)
    assert row["candidate_range"] == [4.0, 5.0] and row["reference_range"] == [3.0, 5.0]
    # seeds 0 and 1 ran in both sets: the paired test over those two, (4, 5) and (5, 4)
    assert row["n_pairs"] == 2 and row["paired_p_value"] == pytest.approx(1.0)
    shares = table["share of B, last 10% of frames"]
    assert shares["difference"] == pytest.approx(0.25)
    assert shares["ci95"][0] == pytest.approx(0.25)  # every value equal within each set
    saved = json.loads((tmp_path / "out" / "backend_match.json").read_text())
    assert [r["dir"] for r in saved["runs"]["candidate"]] == ["n/forward_seed0",
                                                              "n/forward_seed1"]
    assert "analysed_at_commit" in saved and saved["final_episodes"] == 32
    assert "| final sampled return |" in (tmp_path / "out" / "backend_match.md").read_text()


def test_one_candidate_run_gives_a_difference_and_no_test(tmp_path):
    ref = _analysis(tmp_path / "ref.json", [_record(f"g/forward_seed{i}", "forward", v, 1,
                                                    [1.0]) for i, v in enumerate((1, 2, 3))])
    new = _analysis(tmp_path / "new.json", [_record("n/forward_seed7", "forward", 4, 1, [1.0])])
    bm.main(["--reference", str(ref), "--candidate", str(new), "--out", str(tmp_path / "o")])
    line = next(x for x in (tmp_path / "o" / "backend_match.md").read_text().splitlines()
                if x.startswith("| final sampled return"))
    assert "| +2 | — | — | — |" in line  # no interval, no p, no pairs from one run


BAD = {  # the reference is one forward run of seed 0 on Breakout: what each candidate breaks
    "different numbers of final-policy episodes": (
        [_record("n/forward_seed0", "forward", 1, 1, [1.0])], {"final_episodes": 16}),
    "different late fractions": (
        [_record("n/forward_seed0", "forward", 1, 1, [1.0])], {"late_fraction": 0.2}),
    "different envs": ([_record("n/forward_seed0", "forward", 1, 1, [1.0], env="ALE/Pong-v5")],
                       {}),
    "different run lengths": (
        [_record("n/forward_seed0", "forward", 1, 1, [1.0], frames=8192)], {}),
    "different numbers of actions": (
        [_record("n/forward_seed0", "forward", 1, 1, [0.5, 0.5])], {}),
    "a run is counted twice: g/forward_seed0": (
        [_record("./g/forward_seed0", "forward", 1, 1, [1.0])], {}),
    "has final sampled return = nan": (
        [_record("n/forward_seed0", "forward", float("nan"), 1, [1.0])], {}),
    "no forward runs": ([_record("n/reverse_seed0", "reverse", 1, 1, [1.0])], {}),
    "run #0 has no 'direction'": ([{"dir": "n/x"}], {}),
}


@pytest.mark.parametrize("message", BAD)
def test_analyses_that_do_not_compare_are_refused_with_one_line(tmp_path, capsys, message):
    ref = _analysis(tmp_path / "ref.json", [_record("g/forward_seed0", "forward", 1, 1, [1.0])])
    records, settings = BAD[message]
    candidate = _analysis(tmp_path / "new.json", records, **settings)
    with pytest.raises(SystemExit):
        bm.main(["--reference", str(ref), "--candidate", str(candidate),
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert message in err and err.startswith("backend_match.py: error:")
    assert not (tmp_path / "out").exists()  # nothing written for a refused input


def test_the_same_file_twice_on_one_side_is_refused(tmp_path, capsys):
    ref = _analysis(tmp_path / "ref.json", [_record("g/forward_seed0", "forward", 1, 1, [1.0])])
    new = _analysis(tmp_path / "new.json", [_record("n/forward_seed0", "forward", 1, 1, [1.0])])
    with pytest.raises(SystemExit):
        bm.main(["--reference", str(ref), "--candidate", str(new), str(new),
                 "--out", str(tmp_path / "out")])
    assert "a run is counted twice: n/forward_seed0" in capsys.readouterr().err


def test_both_directions_permute_the_labels_only_within_a_direction(tmp_path):
    # the reverse runs score 10 more on both sides, and the candidate ran 3 of its 4 runs
    # reversed, the reference 1 of 4: pooled without strata, the means differ by 5
    ref = _analysis(tmp_path / "gym" / "kl_direction.json", [
        _record(f"g/forward_seed{i}", "forward", v, 1.0, [1.0]) for i, v in
        enumerate((1.0, 2.0, 3.0))] + [_record("g/reverse_seed0", "reverse", 12.0, 1.0, [1.0])])
    new = _analysis(tmp_path / "native" / "kl_direction.json", [
        _record("n/forward_seed0", "forward", 2.0, 1.0, [1.0])] + [
        _record(f"n/reverse_seed{i}", "reverse", v, 1.0, [1.0]) for i, v in
        enumerate((11.0, 12.0, 13.0))])
    result = bm.main(["--reference", str(ref), "--candidate", str(new), "--direction", "both",
                      "--out", str(tmp_path / "out")])
    row = result["comparison"]["final sampled return"]
    assert np.mean([2, 11, 12, 13]) - np.mean([1, 2, 3, 12]) == 5.0
    assert row["by_direction"]["forward"]["difference"] == pytest.approx(0.0, abs=1e-12)
    assert row["by_direction"]["reverse"]["difference"] == pytest.approx(0.0, abs=1e-12)
    assert row["difference"] == pytest.approx(0.0, abs=1e-12)  # the strata's, weighted
    # exact over C(4,1)·C(4,3) = 16 arrangements, all as far from 0 as the observed one
    assert row["exact"] and row["n_arrangements"] == 16
    assert row["p_value"] == pytest.approx(1.0)

    # weights n_ref·n_cand / (n_ref + n_cand): 3·1/4 and 1·3/4, equal here
    one = bm.stratified_compare([([0.0, 0.0, 0.0], [3.0]), ([0.0], [1.0, 1.0, 1.0])])
    assert one["difference"] == pytest.approx(2.0, abs=1e-12)
    assert (tmp_path / "out" / "backend_match_both.json").is_file()
    assert not (tmp_path / "out" / "backend_match.json").exists()


def test_stratified_compare_draws_at_random_past_the_exact_limit():
    rng = np.random.default_rng(1)
    strata = [(list(rng.normal(size=12)), list(rng.normal(size=12) + 3.0)) for _ in range(2)]
    out = bm.stratified_compare(strata, resamples=2000)
    assert not out["exact"] and out["n_arrangements"] == 2704156 ** 2
    assert out["p_value"] < 0.01 and out["ci95"][0] > 2.0
    with pytest.raises(ValueError, match="at least one value on each side"):
        bm.stratified_compare([([1.0], [])])
