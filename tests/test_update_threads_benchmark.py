"""benchmarks/update_threads.py: both variants run the recipe, resolve the thread counts
they name, and the file holds what was measured."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import update_threads  # noqa: E402

from torchrl_mirror.training import available_cores  # noqa: E402


@pytest.mark.slow  # two short MDPO runs
def test_both_variants_run_with_their_thread_counts_and_the_file_matches(tmp_path):
    result = update_threads.main(["--recipe", "mdpo", "--config", "config_minatar",
                                  "--rounds", "1", "--batches", "1", "--out", str(tmp_path),
                                  "--", "collector.frames_per_batch=512", "env.num_envs=8"])
    one, every = result["runs"]
    assert one["threads"]["update"] == 1  # null: as threads=1
    assert every["threads"]["update"] == available_cores()
    assert one["frames"] == every["frames"] == 512
    assert result["paired_ratios"] == [every["fps"] / one["fps"]]
    saved = json.loads((tmp_path / "update_threads_mdpo_config_minatar.json").read_text())
    assert saved == result and str(tmp_path) not in saved["command"]


def test_bad_counts_are_refused_with_one_line(capsys):
    with pytest.raises(SystemExit):
        update_threads.main(["--rounds", "0"])
    assert "--rounds and --batches must be ≥ 1, got 0 and 6" in capsys.readouterr().err
