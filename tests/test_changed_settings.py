"""changed_settings: what a resumed run prints about the settings it changed."""

from __future__ import annotations

from omegaconf import OmegaConf

from torchrl_mirror.training import changed_settings


def test_an_unchanged_interpolation_is_not_reported_and_a_new_group_is(capsys):
    cfg = OmegaConf.create({"env": {"frames": 1000}, "optim": {"total": "${env.frames}"},
                            "sched": {"kind": "linear"}, "checkpoint": {"resume": "b"}})
    saved = {"env": {"frames": 1000}, "optim": {"total": "${env.frames}"}, "sched": None,
             "checkpoint": {"resume": "a"}}
    assert changed_settings({"config": saved}, cfg) == {
        "sched.kind": ("no such setting", "linear")}
    assert capsys.readouterr().out == "resume: sched.kind=linear (the checkpoint had no such " \
                                      "setting)\n"


def test_a_checkpoint_without_a_config_reports_nothing(capsys):
    assert changed_settings({}, OmegaConf.create({"seed": 1})) == {}
    assert capsys.readouterr().out == ""
