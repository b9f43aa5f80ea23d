r"""The recipes' command line: Hydra configs and overrides, one-line errors, no stray folders.

``run_recipe`` composes ``config_dir/<config-name>.yaml`` with the command-line overrides
(``key=value``, ``+key=value``; Hydra's grammar, struct mode so a misspelt key is an
error), checks the config with the recipe's ``check_config`` and only then creates the
run folder (``hydra.run.dir``, default ``outputs/<recipe>/<date_time>``) and calls the
recipe's ``train(cfg, run)``. A configuration error — from Hydra, from ``check_config``
or a ``ConfigError`` raised while building envs and models before training starts —
prints one line ``error: <setting>: <problem>`` and exits with status 2, leaving no run
folder behind.

    python recipes/trpo/train.py --config-name config_atari env.id=ALE/SpaceInvaders-v5
"""

from __future__ import annotations

import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from torchrl_mirror.training.run_folder import RunFolder

__all__ = ["ConfigError", "check", "compose_config", "run_recipe"]


class ConfigError(ValueError):
    """A bad setting. The message starts with the setting's dotted name."""


def check(condition: bool, setting: str, message: str) -> None:
    """Raise ``ConfigError("<setting>: <message>")`` unless ``condition``."""
    if not condition:
        raise ConfigError(f"{setting}: {message}")


def _parse(argv: Sequence[str], default_name: str) -> tuple[str, list[str]]:
    name, overrides = default_name, []
    args = list(argv)
    while args:
        arg = args.pop(0)
        if arg in ("--config-name", "-cn"):
            if not args:
                raise ConfigError("--config-name: missing value")
            name = args.pop(0)
        elif arg.startswith("--config-name="):
            name = arg.split("=", 1)[1]
        elif arg.startswith("-"):
            raise ConfigError(f"{arg}: unknown option (settings are key=value overrides)")
        else:
            overrides.append(arg)
    return name.removesuffix(".yaml"), overrides


def _one_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return " ".join(line.strip() for line in text if line.strip())[:500] or type(err).__name__


def compose_config(
    config_dir: str | Path, config_name: str, overrides: Sequence[str] = ()
) -> tuple[DictConfig, str | None]:
    """A recipe's config as ``run_recipe`` sees it: ``config_dir/<config_name>.yaml`` with
    Hydra's ``overrides``, in struct mode (a misspelt key is an error), without the
    ``hydra`` node. Returns the config and ``hydra.run.dir`` if it was set (else ``None``).

    Raises ``ConfigError`` for a missing config file, and Hydra's or OmegaConf's own
    exception for an override it cannot apply.

    Example:
        >>> from pathlib import Path
        >>> import torchrl_mirror
        >>> recipes = Path(torchrl_mirror.__file__).parents[1] / "recipes"
        >>> cfg, run_dir = compose_config(recipes / "trpo", "config", ["optim.max_kl=0.02"])
        >>> cfg.optim.max_kl, run_dir
        (0.02, None)
    """
    config_dir = Path(config_dir).resolve()
    name = config_name.removesuffix(".yaml")
    if not (config_dir / f"{name}.yaml").exists():
        raise ConfigError(f"--config-name: no {name}.yaml in {config_dir.name}/")
    with initialize_config_dir(config_dir=str(config_dir), version_base="1.3"):
        with_hydra = compose(config_name=name, overrides=list(overrides),
                             return_hydra_config=True)
    run_dir = OmegaConf.to_container(with_hydra.hydra.run, resolve=False).get("dir")
    cfg = OmegaConf.masked_copy(with_hydra, [k for k in with_hydra if k != "hydra"])
    OmegaConf.set_struct(cfg, True)
    if not run_dir or "${" in str(run_dir):  # Hydra's default: ours is per recipe
        run_dir = None
    return cfg, run_dir


def run_recipe(
    config_dir: str | Path,
    default_config: str,
    check_config: Callable[[DictConfig], None],
    train: Callable[[DictConfig, RunFolder], object],
    recipe_name: str,
    argv: Sequence[str] | None = None,
) -> object:
    """Compose, check, create the run folder, train. See the module docstring."""
    argv = sys.argv[1:] if argv is None else argv
    run = None
    try:
        name, overrides = _parse(argv, default_config)
        cfg, run_dir = compose_config(config_dir, name, overrides)
        check_config(cfg)
        run = RunFolder.create(run_dir or RunFolder.default_path(recipe_name), cfg)
        return train(cfg, run)
    except (ConfigError, HydraException, OmegaConfBaseException) as err:
        if run is not None and not run.has_results():
            shutil.rmtree(run.path, ignore_errors=True)
        print(f"error: {_one_line(err)}", file=sys.stderr)
        raise SystemExit(2) from None
