r"""The recipes' command line: Hydra apps, one-line errors, no stray folders.

:func:`hydra_main` makes a recipe script a ``@hydra.main`` app, so Hydra's command line
works as Hydra users know it: ``--help``, ``--cfg job``, ``-cn NAME``, ``--multirun``
(with any launcher plugin, e.g. ``hydra/launcher=joblib``) and the override grammar.
Each job checks its config before any work; a bad setting — a value of the wrong type
(:func:`check_types`), one the recipe's ``check_config`` refuses, or an override Hydra
cannot apply — prints one line ``error: <setting>: <problem>``, exits with status 2 and
removes the job's folder (Hydra creates it first).

:func:`run_recipe` is the same job without Hydra's launcher, for calling a recipe from
Python (the tests do): it composes ``config_dir/<config-name>.yaml`` with the command-line overrides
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

import difflib
import math
import re
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from torchrl_mirror.training.checkpoint import flatten_config
from torchrl_mirror.training.run_folder import RunFolder

__all__ = ["ConfigError", "check", "check_added_settings", "check_types", "compose_config",
           "hydra_main", "run_recipe"]


class ConfigError(ValueError):
    """A bad setting. The message starts with the setting's dotted name."""


def check(condition: bool, setting: str, message: str) -> None:
    """Raise ``ConfigError("<setting>: <message>")`` unless ``condition``."""
    if not condition:
        raise ConfigError(f"{setting}: {message}")


def check_types(cfg: DictConfig, reference: DictConfig | dict) -> None:
    """Raise ``ConfigError`` naming the first setting of ``cfg`` whose value has another
    type than ``reference``'s (the recipe's ``config.yaml``): a bool for a bool, an
    integer for an integer, a number for a float, text for text, a list for a list;
    ``null`` in the reference takes anything. No setting, in the reference or not, may
    be ``inf`` or ``nan`` (nor hold one in a list).

    Example:
        >>> from omegaconf import OmegaConf
        >>> check_types(OmegaConf.create({"seed": "abc"}), {"seed": 0})
        Traceback (most recent call last):
        ...
        torchrl_mirror.training.cli.ConfigError: seed: must be an integer, got 'abc'
    """
    if isinstance(reference, DictConfig):
        reference = OmegaConf.to_container(reference, resolve=False)
    now = flatten_config(OmegaConf.to_container(cfg, resolve=False))
    kinds = {bool: ("a boolean", (bool,)), int: ("an integer", (int,)),
             float: ("a number", (int, float)), str: ("text", (str,)),
             list: ("a list", (list,))}
    for key, value in now.items():  # no setting of any recipe takes inf or NaN
        for item in value if isinstance(value, list) else [value]:
            if isinstance(item, float) and not math.isfinite(item):
                raise ConfigError(f"{key}: must be a finite number, got {value!r}")
    for key, default in flatten_config(reference).items():
        if default is None or key not in now or type(default) not in kinds:
            continue
        value = now[key]
        if isinstance(value, str) and "${" in value:  # an interpolation, resolved later
            continue
        name, allowed = kinds[type(default)]
        if not isinstance(value, allowed) or (isinstance(value, bool) and default is not True
                                               and default is not False):
            raise ConfigError(f"{key}: must be {name}, got {value!r}")


def known_settings(config_dir: Path) -> set[str]:
    """Every setting any config file of the recipe names (``config*.yaml`` and the group
    files, ``@package _global_`` ones at the root, others under their group), and the
    groups themselves: what a ``+key=value`` override may add."""
    known = set()
    for path in Path(config_dir).rglob("*.yaml"):
        group = path.parent.relative_to(config_dir).as_posix()
        if group != ".":
            known.add(group.replace("/", "."))
        tree = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
        if not isinstance(tree, dict):
            continue
        tree = {k: v for k, v in tree.items() if k not in ("defaults", "hydra")}
        root = ("" if group == "." or "@package _global_" in path.read_text()
                else group.replace("/", "."))
        for key in flatten_config({root: tree} if root else tree):
            parts = key.split(".")
            known.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
    return known


def check_added_settings(overrides: Sequence[str], config_dir: Path) -> None:
    """Refuse a ``+key=value`` (or ``++key=value``) override whose key no config file of
    the recipe names: Hydra adds it, nothing reads it, and the run would go on with the
    setting the user meant to change at its default. Raises ``ConfigError`` naming it.

    Example:
        >>> from pathlib import Path
        >>> import torchrl_mirror
        >>> recipes = Path(torchrl_mirror.__file__).parents[1] / "recipes"
        >>> check_added_settings(["+optim.maxkl=0.1"], recipes / "trpo")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        torchrl_mirror.training.cli.ConfigError: optim.maxkl: not a setting ... optim.max_kl?
        >>> check_added_settings(["+env.reward_scale=0.5"], recipes / "trpo")  # env/acrobot
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    added = [o for o in OverridesParser.create().parse_overrides(list(overrides))
             if (o.is_add() or o.is_force_add()) and not o.key_or_group.startswith("hydra")]
    if not added:
        return
    known = known_settings(Path(config_dir))
    for override in added:
        key = override.key_or_group
        if key not in known:
            close = difflib.get_close_matches(key, sorted(known), n=1)
            hint = f"; did you mean {close[0]}?" if close else ""
            raise ConfigError(f"{key}: not a setting of this recipe (a + override adds a "
                              f"key that nothing reads){hint}")


def check_resume_is_this_recipes(cfg: DictConfig, config_dir: Path) -> None:
    """Refuse ``checkpoint.resume`` when the checkpoint's config has top-level settings
    that no config file of this recipe names (``sampling`` is TRPO's, ``step_size``
    MDPO's, ``value`` REPS's, ``workers`` A3C's): it is another recipe's, and its
    networks and optimizer states would not fit. Raises ``ConfigError`` naming them."""
    from torchrl_mirror.training.checkpoint import load_checkpoint

    resume = (cfg.get("checkpoint") or {}).get("resume")
    if resume is None:
        return
    saved = (load_checkpoint(resume).get("config") or {}).keys()
    known = {key.split(".")[0] for key in known_settings(Path(config_dir))}
    foreign = sorted(set(saved) - known)
    if foreign:
        raise ConfigError(f"checkpoint.resume: the checkpoint is another recipe's (its config "
                          f"has {', '.join(foreign)}, which this recipe does not)")


def _reference(config_dir: Path) -> dict:
    """The recipe's ``config.yaml`` as written: every setting with its default's type."""
    tree = OmegaConf.to_container(OmegaConf.load(config_dir / "config.yaml"), resolve=False)
    return {k: v for k, v in tree.items() if k not in ("defaults", "hydra")}


def _remove_setup(run_dir: Path, names: Sequence[str]) -> None:
    """Undo what was written before training (Hydra's ``.hydra/`` and log, our
    ``config.yaml``), and the folder itself if that leaves it empty; a folder with
    results, or with files of the user's, keeps them."""
    if not run_dir.is_dir() or RunFolder(run_dir).has_results():
        return
    for name in (*names, "config.yaml"):
        target = run_dir / name
        if target.is_dir():
            shutil.rmtree(target, ignore_errors=True)
        elif target.exists():
            target.unlink()
    if not any(run_dir.iterdir()):
        run_dir.rmdir()


def _job(cfg: DictConfig, run_dir: Path, config_dir: Path,
         check_config: Callable[[DictConfig], None],
         train: Callable[[DictConfig, RunFolder], object],
         setup_files: Sequence[str] = (), overrides: Sequence[str] = ()) -> object:
    """Check, then create the run folder and train; on a config error undo the folder's
    setup (``setup_files``: what Hydra wrote there) and re-raise."""
    try:
        check_added_settings(overrides, config_dir)
        check_types(cfg, _reference(config_dir))
        check_config(cfg)
        check_resume_is_this_recipes(cfg, config_dir)
        run = RunFolder.create(run_dir, cfg)
        return train(cfg, run)
    except (ConfigError, HydraException, OmegaConfBaseException):
        _remove_setup(run_dir, setup_files)
        raise
    except RuntimeError as err:  # a resume whose networks have other shapes than this run's
        if "loading state_dict" not in str(err) or cfg.checkpoint.get("resume") is None:
            raise
        _remove_setup(run_dir, setup_files)
        raise ConfigError(
            f"checkpoint.resume: the checkpoint's networks do not fit this run's "
            f"({_one_line(err)[:200]}); resume with the model settings it was trained with "
            "(the resume: lines above name the changed ones)") from None


class _WithoutJobErrorLine:
    """``sys.stderr`` minus the line Hydra writes before re-raising a failed job's error
    ("Error executing job with overrides: [...]"): our one line follows it."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        if text.startswith("Error executing job with overrides:"):
            return len(text)
        return self._stream.write(text)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def hydra_main(config_dir: str | Path, default_config: str,
               check_config: Callable[[DictConfig], None],
               train: Callable[[DictConfig, RunFolder], object]) -> None:
    """Run the recipe as a ``@hydra.main`` app (see the module docstring); call it from
    the script's ``if __name__ == "__main__":``."""
    import os

    import hydra
    from hydra.core.hydra_config import HydraConfig

    config_dir = Path(config_dir).resolve()
    # Hydra then raises its errors to us instead of printing a trace and exiting 1
    os.environ.setdefault("HYDRA_FULL_ERROR", "1")

    @hydra.main(config_path=str(config_dir), config_name=default_config, version_base="1.3")
    def app(cfg: DictConfig) -> object:
        hydra_cfg = HydraConfig.get()
        written = (hydra_cfg.output_subdir or ".hydra", f"{hydra_cfg.job.name}.log")
        return _job(cfg, Path(hydra_cfg.runtime.output_dir), config_dir, check_config,
                    train, setup_files=written, overrides=list(hydra_cfg.overrides.task))

    stderr, sys.stderr = sys.stderr, _WithoutJobErrorLine(sys.stderr)
    try:
        app()
    except (ConfigError, HydraException, OmegaConfBaseException) as err:
        print(f"error: {_explained(err, config_dir)}", file=stderr)
        raise SystemExit(2) from None
    finally:
        sys.stderr = stderr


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


_NO_SUCH_KEY = re.compile(r"^Could not override '([^']+)'\. To append to your config use \+")
_NO_SUCH_OPTION = re.compile(r"Could not find '([^'/]+)/([^']+)' Available options in '[^']+': "
                             r"(.*?) Config search path:")


def _explained(err: BaseException, config_dir: Path) -> str:
    """The one line for ``err``; Hydra's "Could not override 'optim.maxkl'. To append to
    your config use +optim.maxkl=..." becomes "optim.maxkl: not a setting of this recipe;
    did you mean optim.max_kl?" (its advice adds a key that nothing reads)."""
    line = _one_line(err)
    option = _NO_SUCH_OPTION.search(line)  # a group option: the options, not the search path
    if option is not None:
        group, name, options = option.groups()
        close = difflib.get_close_matches(name, options.split(), n=1)
        return (f"{group}: no option {name!r} (options: {', '.join(options.split())})"
                + (f"; did you mean {group}={close[0]}?" if close else ""))
    match = _NO_SUCH_KEY.match(line)
    if match is None:
        return line
    key = match.group(1)
    close = difflib.get_close_matches(key, sorted(known_settings(config_dir)), n=1)
    return f"{key}: not a setting of this recipe" + (f"; did you mean {close[0]}?"
                                                    if close else "")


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
    config_dir = Path(config_dir).resolve()
    try:
        name, overrides = _parse(argv, default_config)
        cfg, run_dir = compose_config(config_dir, name, overrides)
        return _job(cfg, Path(run_dir or RunFolder.default_path(recipe_name)), config_dir,
                    check_config, train, overrides=overrides)
    except (ConfigError, HydraException, OmegaConfBaseException) as err:
        print(f"error: {_explained(err, config_dir)}", file=sys.stderr)
        raise SystemExit(2) from None
