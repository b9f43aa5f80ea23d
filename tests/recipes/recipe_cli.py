"""What the recipe tests share: a recipe's module and its configs in the test process, the
one-line error contract checked in-process, and one real command line per recipe.

A bad setting is checked where it is caught: ``check_config`` on the config Hydra's compose
API builds (most settings), or ``run_recipe`` in this process (an override Hydra refuses,
or a setting only the env or the checkpoint can judge). ``cli`` starts the real script, once
per recipe, for what only a new process shows: the exit status and stderr of a command.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import io
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest
import torch
from omegaconf import DictConfig

from torchrl_mirror.training import ConfigError, compose_config, run_recipe

ROOT = Path(__file__).resolve().parents[2]
RECIPES = ROOT / "recipes"


@functools.cache
def recipe(name: str) -> ModuleType:
    """``recipes/<name>/train.py`` as a module (its ``__main__`` guard keeps it inert)."""
    path = RECIPES / name / "train.py"
    spec = importlib.util.spec_from_file_location(f"recipes_{name}_train", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def compose(name: str, *overrides: str, config: str = "config") -> DictConfig:
    """The recipe's config with ``overrides``, exactly as its command line composes it."""
    cfg, _ = compose_config(RECIPES / name, config, overrides)
    return cfg


def check_config_error(name: str, *overrides: str, config: str = "config") -> str:
    """The ``ConfigError`` message the recipe's ``check_config`` gives these overrides."""
    cfg = compose(name, *overrides, config=config)
    with pytest.raises(ConfigError) as err:
        recipe(name).check_config(cfg)
    return str(err.value)


def run_in_process(name: str, run_dir: Path, *overrides: str,
                   stdout: io.StringIO | None = None) -> tuple[int, str]:
    """The recipe's job as ``run_recipe`` runs it, in this process: returns the exit
    status and what it printed to stderr (``stdout``, if given, collects what it printed
    there). Torch's thread count and RNG are restored."""
    module = recipe(name)
    threads, rng = torch.get_num_threads(), torch.get_rng_state()
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr), \
                contextlib.redirect_stdout(stdout if stdout is not None else io.StringIO()):
            run_recipe(RECIPES / name, "config", module.check_config, module.train,
                       recipe_name=name, argv=[f"hydra.run.dir={run_dir}", *overrides])
        code = 0
    except SystemExit as exit_:
        code = exit_.code
    finally:
        torch.set_num_threads(threads)
        torch.set_rng_state(rng)
    return code, stderr.getvalue()


def options_first(*args: str) -> list[str]:
    """Hydra's argument order: ``--config-name NAME`` (or ``-cn NAME``) before the
    ``key=value`` overrides, as argparse needs; the tests' helpers take them anywhere."""
    args, options, rest = list(args), [], []
    while args:
        arg = args.pop(0)
        if arg in ("--config-name", "-cn") and args:
            options += [arg, args.pop(0)]
        else:
            rest.append(arg)
    return [*options, *rest]


def cli(script: Path, *args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    """The script in a new Python process, from the repository root."""
    return subprocess.run([sys.executable, str(script), *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)


def assert_one_line_error(code: int, stderr: str, message: str, run_dir: Path) -> None:
    """Exit status 2, stderr exactly ``error: <message>``, and no run folder left."""
    assert code == 2, stderr
    assert stderr.strip().splitlines() == [f"error: {message}"]
    assert not run_dir.exists()
