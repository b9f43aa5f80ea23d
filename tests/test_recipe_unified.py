"""recipes/unified: the exact experiments run, write their outputs, and show the claims."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
RECIPE = ROOT / "recipes" / "unified" / "run.py"


def _load_recipe():
    spec = importlib.util.spec_from_file_location("unified_recipe", RECIPE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _config(**overrides):
    cfg = OmegaConf.load(RECIPE.parent / "config.yaml")
    cfg.pop("hydra")
    cfg.garnet.n_states = 12
    cfg.n_iterations = 12
    for key, value in overrides.items():
        OmegaConf.update(cfg, key, value)
    return cfg


def test_recipe_writes_outputs_and_shows_md_equals_da(tmp_path):
    recipe = _load_recipe()
    summary = recipe.run(_config(), tmp_path)
    assert (tmp_path / "optimality_gap.png").stat().st_size > 10_000
    table = (tmp_path / "iterations_to_target.md").read_text()
    assert "| trpo_exact |" in table and "river_swim" in table
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    for name in ("garnet", "river_swim"):
        traces = on_disk["results"][name]
        # MD with constant η traces the same policies as DA with η_k = kη
        md, da = traces["trpo_exact"]["gaps"], traces["da_conditional"]["gaps"]
        assert max(abs(a - b) for a, b in zip(md[1:], da[1:], strict=True)) < 1e-9
        for method, trace in traces.items():
            assert trace["gaps"][-1] < trace["gaps"][0], method
            assert min(trace["gaps"]) > -1e-12, method
    assert summary["config"]["n_iterations"] == 12


def test_recipe_rejects_bad_settings(tmp_path):
    recipe = _load_recipe()
    with pytest.raises(ValueError, match="methods: unknown method 'ppo'"):
        recipe.run(_config(methods=["ppo"]), tmp_path)
    with pytest.raises(ValueError, match="schedule: step_size must be"):
        recipe.run(_config(**{"schedule.step_size": -1.0}), tmp_path)
    with pytest.raises(ValueError, match="mdps: unknown MDP 'gridworld'"):
        recipe.run(_config(mdps=["gridworld"]), tmp_path)
    assert not any(tmp_path.iterdir())  # nothing half-written


@pytest.mark.parametrize("override,message", [
    ("schedule.kind=cosine", "schedule: schedule kind must be one of"),
    ("n_iterations=abc", "n_iterations must be an integer ≥ 1, got 'abc'"),
    ("garnet.branching=99", "garnet: branching must be in"),
])
def test_a_composed_bad_setting_is_named_before_anything_is_written(tmp_path, override,
                                                                    message):
    with initialize_config_dir(config_dir=str(RECIPE.parent), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[override])
    with pytest.raises(ValueError) as err:
        _load_recipe().run(cfg, tmp_path)
    assert str(err.value).startswith(message)
    assert not any(tmp_path.iterdir())


def test_recipe_cli_reports_one_line_error(tmp_path):
    run_dir = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, str(RECIPE), f"hydra.run.dir={run_dir}", "n_iterations=abc"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: n_iterations must be an integer ≥ 1, got 'abc'"]
    assert not run_dir.exists()  # no half-written run folder is left behind
