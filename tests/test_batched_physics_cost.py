"""benchmarks/batched_physics_cost.py: both ways are measured on both envs, and the
table reports what the JSON holds."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import batched_physics_cost  # noqa: E402


def test_the_raw_comparison_covers_both_envs_and_the_files_match(tmp_path):
    result = batched_physics_cost.main(["--rounds", "1", "--steps", "20", "--frames", "0",
                                        "--out", str(tmp_path)])
    assert [row["env"] for row in result["rows"]] == ["Acrobot-v1", "Pendulum-v1"]
    for row in result["rows"]:
        assert row["raw_speedup"] == pytest.approx(row["raw_us"]["gymnasium"]
                                                   / row["raw_us"]["batched"])
        assert "recipe" not in row
    assert json.loads((tmp_path / "batched_physics_cost.json").read_text()) == result
    assert f"| {result['rows'][0]['raw_speedup']:.2f} | — |" in (
        tmp_path / "batched_physics_cost.md").read_text()


def test_bad_settings_are_refused_naming_them(capsys):
    with pytest.raises(SystemExit):
        batched_physics_cost.main(["--frames", "-1"])
    assert "--frames" in capsys.readouterr().err
