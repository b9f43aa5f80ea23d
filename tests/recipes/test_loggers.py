"""The run's logger: every backend of TorchRL's get_logger that is installed is accepted
(one line naming the setting otherwise), the config is logged as hyperparameters, and
wandb runs offline, with no network."""

from __future__ import annotations

import importlib.util

import pytest
from recipe_cli import check_config_error

from torchrl_mirror.training import LOGGER_BACKENDS, RunFolder, Tracker

CONFIG = {"optim": {"max_kl": 0.01}, "model": {"hidden": [64, 64]}, "seed": 3}


def _tracker(tmp_path, backend: str) -> Tracker:
    run = RunFolder(tmp_path / "run")
    return Tracker(run, algorithm="trpo", env_id="CartPole-v1", total_frames=20,
                   evaluate=lambda: 1.5, eval_interval=10, logger_backend=backend,
                   hparams=CONFIG, progress=False)


def _run(tracker: Tracker) -> None:
    tracker.start()
    for _ in range(2):
        tracker.update(10)
        tracker.log({"kl": 0.004})
    tracker.finish()


def test_every_get_logger_backend_and_none_is_a_choice():
    assert set(LOGGER_BACKENDS) == {"csv", "tensorboard", "wandb", "mlflow", "trackio", "none"}


def test_an_unknown_backend_is_named():
    assert check_config_error("trpo", "logger.backend=neptune") == (
        "logger.backend: one of ['csv', 'tensorboard', 'wandb', 'mlflow', 'trackio', "
        "'none'], got 'neptune'")


def test_a_backend_whose_package_is_missing_is_named(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "mlflow" else real(name, *a))
    assert check_config_error("reps", "logger.backend=mlflow") == (
        "logger.backend: mlflow is not installed (pip install 'torchrl-mirror[mlflow]')")


def test_the_csv_logger_records_the_config_as_hyperparameters(tmp_path):
    _run(_tracker(tmp_path, "csv"))
    (text,) = (tmp_path / "run" / "trpo" / "texts").glob("hparams*.txt")
    lines = text.read_text().splitlines()
    assert {"optim.max_kl: 0.01", "model.hidden: [64, 64]", "seed: 3"} <= set(lines)
    kl = (tmp_path / "run" / "trpo" / "scalars" / "train" / "kl.csv").read_text()
    assert [line.split(",")[0] for line in kl.splitlines()] == ["10", "20"]


def test_wandb_runs_offline_and_records_the_config_and_the_scalars(tmp_path, monkeypatch):
    pytest.importorskip("wandb")
    monkeypatch.setenv("WANDB_SILENT", "true")
    monkeypatch.delenv("WANDB_API_KEY", raising=False)  # offline needs no account
    _run(_tracker(tmp_path, "wandb"))
    (record,) = (tmp_path / "run" / "wandb").glob("offline-run-*/run-*.wandb")
    data = record.read_bytes()
    assert b"optim.max_kl" in data and b"train/kl" in data and b"eval/return" in data
    assert not list((tmp_path / "run" / "wandb").glob("run-*"))  # no online run
