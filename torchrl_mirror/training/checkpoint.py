"""Atomic checkpoints: a crash mid-save never leaves a corrupt or half-written file."""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path

import torch

from torchrl_mirror.training.run_folder import atomic_write_bytes

__all__ = ["save_checkpoint", "load_checkpoint", "check_same_env", "changed_settings",
           "parameter_checksum", "flatten_config"]

_FORMAT = "torchrl_mirror.checkpoint/1"


def save_checkpoint(path: str | Path, state: dict) -> Path:
    """``torch.save`` ``state`` to ``path`` atomically (temporary file, then rename).

    The file carries ``"code_version"``, the code that wrote it: ``state``'s own (a
    recipe passes the commit its run started on, as its summary.json records it), else
    :func:`~torchrl_mirror.training.code_version` now. A resume's ``resumed_from`` can so
    name the code the checkpoint came from.
    """
    from torchrl_mirror.training.provenance import code_version

    buffer = io.BytesIO()
    stamp = state["code_version"] if "code_version" in state else code_version()
    torch.save({"format": _FORMAT, **state, "code_version": stamp}, buffer)
    atomic_write_bytes(Path(path), buffer.getvalue())
    return Path(path)


def load_checkpoint(path: str | Path, setting: str = "checkpoint.resume") -> dict:
    """Load a checkpoint written by :func:`save_checkpoint` with
    ``torch.load(weights_only=True)``: a file holding anything but tensors and plain data
    (numbers, strings, lists, dicts) is refused unread. A missing, foreign or corrupt file
    raises ``ConfigError`` naming ``setting``."""
    from torchrl_mirror.training.cli import ConfigError

    path = Path(path)
    if path.is_dir():
        candidates = sorted(path.glob("*.pt"))
        if not candidates:
            raise ConfigError(f"{setting}: no checkpoint (*.pt) in {path}")
        path = candidates[-1]
    if not path.exists():
        raise ConfigError(f"{setting}: no such checkpoint {str(path)!r}")
    try:  # weights_only: tensors and plain data only, so loading runs no code from the file
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # any unpickling failure means a corrupt or foreign file
        text = str(err).strip()
        reason = ("it holds Python objects, not only tensors and plain data"
                  if "Weights only load failed" in text else
                  "the file is empty" if path.stat().st_size == 0 else
                  f"a truncated or corrupt file: {text.splitlines()[0]}" if text else
                  f"a truncated or corrupt file: {type(err).__name__}")
        raise ConfigError(
            f"{setting}: {str(path)!r} is not a readable checkpoint ({reason})"
        ) from None
    if not isinstance(state, dict) or state.get("format") != _FORMAT:
        raise ConfigError(f"{setting}: {str(path)!r} is not a torchrl_mirror checkpoint")
    return state


def check_same_env(state: dict, cfg, setting: str = "checkpoint.resume") -> None:
    """Refuse to resume a checkpoint trained on another ``env.id``, with staggered starts
    on one side only (``env.stagger_starts``: the saved envs' layers differ), or on Atari
    frames built another way (``env.grayscale``; checkpoints from before that setting were
    trained on RGB frames through TorchRL's GrayScale, i.e. ``transform``)."""
    from torchrl_mirror.envs import is_atari
    from torchrl_mirror.training.cli import ConfigError

    saved = (state.get("config") or {}).get("env") or {}
    if "id" in saved and saved["id"] != cfg.env.id:
        raise ConfigError(f"{setting}: the checkpoint was trained on env.id={saved['id']}, "
                          f"this run has env.id={cfg.env.id}")
    collected = (state.get("runtime") or {}).get("collector") is not None  # exact resume
    if collected and "num_envs" in saved and saved["num_envs"] != cfg.env.num_envs:
        raise ConfigError(f"{setting}: the checkpoint's envs ran {saved['num_envs']} copies, "
                          f"this run has env.num_envs={cfg.env.num_envs} (add "
                          f"env.num_envs={saved['num_envs']})")
    if collected and "stagger_starts" in cfg.env:
        was, now = bool(saved.get("stagger_starts", False)), bool(cfg.env.stagger_starts)
        if was != now:  # the saved env has (or lacks) a wrapper layer per copy
            raise ConfigError(f"{setting}: the checkpoint was trained with "
                              f"env.stagger_starts={str(was).lower()}, this run has "
                              f"env.stagger_starts={str(now).lower()} (add "
                              f"env.stagger_starts={str(was).lower()})")
    if is_atari(cfg.env.id):
        was, now = saved.get("grayscale", "transform"), cfg.env.grayscale
        if was != now:
            raise ConfigError(f"{setting}: the checkpoint was trained with env.grayscale={was}, "
                              f"this run has env.grayscale={now} (add env.grayscale={was})")


def flatten_config(tree, prefix: str = "") -> dict:
    """A nested config (dicts or any mapping) as ``{"optim.max_kl": 0.01, ...}``: one entry
    per leaf.

    Example:
        >>> flatten_config({"optim": {"max_kl": 0.01}, "seed": 0})
        {'optim.max_kl': 0.01, 'seed': 0}
    """
    if not isinstance(tree, Mapping):
        return {prefix: tree}
    out = {}
    for key, value in tree.items():
        out.update(flatten_config(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


def changed_settings(state: dict, cfg, *, report: bool = True) -> dict[str, tuple]:
    """``{setting: (the checkpoint's, this run's)}`` for every setting of ``cfg`` that
    differs from the config saved in the checkpoint (``checkpoint.resume`` aside). A
    resumed run uses this run's settings; with ``report`` it prints one line for each.

    Example:
        >>> from omegaconf import OmegaConf
        >>> cfg = OmegaConf.create({"optim": {"max_kl": 0.001}, "checkpoint": {"resume": "a"}})
        >>> changed_settings({"config": {"optim": {"max_kl": 0.01}}}, cfg)
        resume: optim.max_kl=0.001 (the checkpoint had 0.01)
        {'optim.max_kl': (0.01, 0.001)}
    """
    from omegaconf import OmegaConf

    # like with like: the recipes save the config unresolved (interpolations as written)
    saved = flatten_config(state.get("config") or {})
    if not saved:  # a checkpoint without its config: nothing to compare
        return {}
    now = flatten_config(OmegaConf.to_container(cfg, resolve=False))
    missing = "no such setting"
    changed = {k: (saved.get(k, missing), v) for k, v in now.items()
               if k != "checkpoint.resume" and saved.get(k, missing) != v}
    if report:
        for key, (was, value) in changed.items():
            print(f"resume: {key}={value} (the checkpoint had {was})")
    return changed


def parameter_checksum(module: torch.nn.Module) -> float:
    """Σ_i (i + 1) · Σ θ_i over the parameters in float64: equal for identical parameters.
    Recipes record it right after loading a checkpoint, so a test can check the resume."""
    return sum((i + 1) * p.detach().double().sum().item()
               for i, p in enumerate(module.parameters()))
