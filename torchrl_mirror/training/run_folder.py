"""The run folder: config, summary, curves and checkpoints, every file written atomically."""

from __future__ import annotations

import json
import os
import tempfile
from datetime import datetime
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

__all__ = ["RunFolder", "atomic_write_bytes"]


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file and ``os.replace``: a reader sees
    the old file or the new one, never half of one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class RunFolder:
    """One run's folder: ``config.yaml``, ``summary.json``, ``checkpoints/``, logs."""

    RESULTS = ("summary.json", "checkpoints")

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    @staticmethod
    def default_path(recipe: str) -> Path:
        return Path("outputs") / recipe / datetime.now().strftime("%Y-%m-%d_%H-%M-%S")

    @classmethod
    def create(cls, path: str | Path, cfg: DictConfig) -> RunFolder:
        run = cls(path)
        run.path.mkdir(parents=True, exist_ok=True)
        run.write_text("config.yaml", OmegaConf.to_yaml(cfg))
        return run

    def has_results(self) -> bool:
        return any((self.path / name).exists() for name in self.RESULTS)

    def write_text(self, name: str, text: str) -> Path:
        target = self.path / name
        atomic_write_bytes(target, text.encode())
        return target

    def write_json(self, name: str, obj) -> Path:
        return self.write_text(name, json.dumps(obj, indent=1))

    @property
    def checkpoints(self) -> Path:
        return self.path / "checkpoints"
