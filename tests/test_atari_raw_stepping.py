"""benchmarks/atari_raw_stepping.py: AtariVectorEnv is stepped with v5's settings in a
worker process, the files hold what was measured, and no path of the machine is recorded."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import atari_raw_stepping  # noqa: E402


@pytest.mark.slow  # 9 s on a 2-core AMD EPYC: keeps the fast tier under 5 minutes
def test_ale_vector_alone_is_measured_and_the_files_match(tmp_path):
    result = atari_raw_stepping.main(["--threads", "1", "--rounds", "1", "--seconds", "0.2",
                                      "--envs", "2", "--out", str(tmp_path)])
    (row,) = result["rows"]
    assert row["threads"] == 1 and row["ale_vector"] > 0 and "envpool" not in row
    assert json.loads((tmp_path / "atari_raw_stepping.json").read_text()) == result
    assert f"| 1 | {row['ale_vector']:,.0f} | not measured |" in (
        tmp_path / "atari_raw_stepping.md").read_text()


def test_ale_vector_is_measured_with_the_backends_own_v5_settings():
    from torchrl_mirror.envs.ale_vector import v5_vector_settings

    env, settings = atari_raw_stepping.make_backend("ale_vector", 1, 1)
    obs, *_ = env.step(np.zeros(1, dtype=np.int64))
    assert obs.shape == (1, 1, 64, 64)
    assert settings == v5_vector_settings(4, 0.25, 64)


def test_the_envpool_interpreter_is_not_recorded():
    shown = atari_raw_stepping.shown_arguments(
        ["--envpool-python", "/somewhere/bin/python", "--envpool-python=/x/python",
         "--rounds", "1"])
    assert shown == ["--envpool-python", "<envpool python>",
                     "--envpool-python=<envpool python>", "--rounds", "1"]


@pytest.mark.parametrize("argv,named", [(["--threads", "a,b"], "--threads"),
                                        (["--envpool-python", "/no/such/python"],
                                         "--envpool-python")])
def test_bad_settings_are_refused_naming_them(argv, named, capsys):
    with pytest.raises(SystemExit):
        atari_raw_stepping.main(argv)
    assert named in capsys.readouterr().err
