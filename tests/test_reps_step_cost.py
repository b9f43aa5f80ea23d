"""benchmarks/reps_step_cost.py: the cached and the plain REPS step end at the same
parameters, and the table reports what the JSON holds."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import reps_step_cost  # noqa: E402


def test_cached_and_plain_steps_agree_and_the_files_match(tmp_path):
    result = reps_step_cost.main(["--rounds", "1", "--batch", "256", "--fit-steps", "5",
                                  "--out", str(tmp_path)])
    assert result["max_parameter_gap"] < 1e-10
    assert result["speedup"] == pytest.approx(result["median_s"]["plain"]
                                              / result["median_s"]["cached"])
    assert json.loads((tmp_path / "reps_step_cost.json").read_text()) == result
    assert f"| {result['speedup']:.2f} |" in (tmp_path / "reps_step_cost.md").read_text()


def test_bad_settings_are_refused_naming_them(capsys):
    with pytest.raises(SystemExit):
        reps_step_cost.main(["--batch", "1"])
    assert "--batch" in capsys.readouterr().err
