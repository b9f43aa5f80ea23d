"""benchmarks/resize_kernels.py: Breakout's ball under the two backends' resize kernels."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

pytest.importorskip("ale_py")
_spec = importlib.util.spec_from_file_location(
    "resize_kernels", Path(__file__).resolve().parents[1] / "benchmarks" / "resize_kernels.py")
rk = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rk)


def test_the_ball_is_measured_on_both_backends_and_the_file_names_its_commit(tmp_path):
    result = rk.main(["--steps", "120", "--out", str(tmp_path)])
    saved = json.loads((tmp_path / "resize_kernels.json").read_text())
    assert saved == json.loads(json.dumps(result)) and saved["commit"]
    assert saved["command"] == "bash .ci/venv python benchmarks/resize_kernels.py --steps 120"
    assert 0 < saved["ball_frames"] <= 120
    native, gym = saved["ball"]["ale_vector"], saved["ball"]["gymnasium"]
    # both kernels average the pixels they cover: the ball's mass is the same on each
    assert native["mass"] == pytest.approx(gym["mass"], rel=0.1)
    assert 0 < native["peak"] <= 1 and 0 < gym["peak"] <= 1 and native["lit_pixels"] >= 1
    # the frames differ only where the kernels do (tests/envs/test_ale_vector.py's bound)
    assert 0.0 < saved["frame_difference"]["mean"] < 0.015
    assert "| native (ale-py C++) |" in (tmp_path / "resize_kernels.md").read_text()


def test_no_steps_is_refused_with_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        rk.main(["--steps", "0", "--out", str(tmp_path / "out")])
    assert stop.value.code == 2 and not (tmp_path / "out").exists()
    assert capsys.readouterr().err.strip() == "error: --steps: must be ≥ 1, got 0"
