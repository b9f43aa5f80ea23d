"""benchmarks/atari_backends.py: the runs it times are the backends it names, side by side
when asked, and a bad request is refused before any run."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import atari_backends  # noqa: E402


@pytest.mark.parametrize("argv, message", [
    (["--side-by-side", "0"], "--rounds, --batches and --side-by-side must be ≥ 1, got 3, 3 "
                              "and 0"),
    (["--rounds", "0"], "must be ≥ 1, got 0, 3 and 1"),
    (["--side-by-side", "2", "--cases", "gymnasium_update_all_cores"],
     "--cases gymnasium_update_all_cores: side by side every run's update has one thread"),
    (["--cases", "envpool"], "argument --cases: invalid choice: 'envpool'"),
])
def test_bad_requests_are_refused_with_one_line_before_any_run(argv, message, capsys,
                                                               monkeypatch):
    monkeypatch.setattr(atari_backends, "recipe_summary",
                        lambda *a, **k: pytest.fail("a run started"))
    with pytest.raises(SystemExit):
        atari_backends.main(argv)
    error = capsys.readouterr().err.strip().splitlines()[-1]  # argparse's usage, then it
    assert error.startswith("atari_backends.py: error: ") and message in error


@pytest.mark.slow  # four one-batch Breakout runs, two at a time
def test_side_by_side_runs_start_together_with_one_update_thread_and_sum(tmp_path):
    result = atari_backends.main(["--rounds", "1", "--batches", "1", "--side-by-side", "2",
                                  "--cases", "ale_vector_interleave2", "--out",
                                  str(tmp_path)])
    gym, native = result["runs"]
    assert [gym["backend"], native["backend"]] == ["gymnasium", "ale_vector_interleave2"]
    for case in (gym, native):
        assert [r["seed"] for r in case["side_by_side"]] == [0, 1]
        assert [r["frames"] for r in case["side_by_side"]] == [4096, 4096]
        assert case["fps"] == sum(r["fps"] for r in case["side_by_side"])
    assert result["ratios"] == {"ale_vector_interleave2": [native["fps"] / gym["fps"]]}
    assert "paired_ratios" not in result  # no plain ale_vector case was timed
    saved = json.loads((tmp_path / "atari_backends.json").read_text())
    assert saved == result and saved["side_by_side"] == 2
    assert str(tmp_path) not in saved["command"]
