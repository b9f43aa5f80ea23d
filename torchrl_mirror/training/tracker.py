r"""One run's bookkeeping, the same in every recipe: frames, tqdm progress, the TorchRL
logger, periodic evaluation (excluded from training time), summary.json and the
learning-curve PNG.

The protocol (shared across recipes and benchmarks): evaluate at frame 0 and whenever
``eval_interval`` more frames have been collected, at update boundaries, and once more at
the end; ``wall_s`` and ``fps`` count training time only.

Example:
    >>> import tempfile
    >>> from torchrl_mirror.training import RunFolder
    >>> run = RunFolder(tempfile.mkdtemp())
    >>> tracker = Tracker(run, algorithm="demo", env_id="none", total_frames=20,
    ...                   evaluate=lambda: 1.0, eval_interval=10, logger_backend="none",
    ...                   progress=False)
    >>> tracker.start()
    >>> for _ in range(4):
    ...     _ = tracker.update(5)
    >>> summary = tracker.finish()
    >>> [frame for frame, _ in summary["eval_curve"]], summary["frames"]
    ([0, 10, 20], 20)
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

import tqdm
from torchrl.record.loggers import get_logger

from torchrl_mirror.training.checkpoint import flatten_config
from torchrl_mirror.training.provenance import code_version
from torchrl_mirror.training.run_folder import RunFolder
from torchrl_mirror.training.summary import EvalCurve

__all__ = ["Tracker", "LOGGER_BACKENDS", "LOGGER_PACKAGES", "flat_hparams", "make_logger"]

# every backend of TorchRL's get_logger, and "none"; those other than csv need a package
LOGGER_BACKENDS = ("csv", "tensorboard", "wandb", "mlflow", "trackio", "none")
"""``logger.backend`` settings: TorchRL's ``get_logger`` backends, or ``"none"``."""
LOGGER_PACKAGES = {"tensorboard": "tensorboard", "wandb": "wandb", "mlflow": "mlflow",
                   "trackio": "trackio"}


def flat_hparams(config: Mapping) -> dict[str, bool | int | float | str]:
    """A nested config as ``{"optim.max_kl": 0.01, ...}`` with scalar values (lists and
    ``None`` as text), the form every TorchRL logger's ``log_hparams`` accepts.

    Example:
        >>> flat_hparams({"optim": {"max_kl": 0.01}, "model": {"hidden": [64, 64]},
        ...               "checkpoint": {"resume": None}})
        {'optim.max_kl': 0.01, 'model.hidden': '[64, 64]', 'checkpoint.resume': 'None'}
    """
    return {key: value if isinstance(value, bool | int | float | str) else str(value)
            for key, value in flatten_config(config).items()}


def make_logger(backend: str, run: RunFolder, experiment: str, *,
                project: str = "torchrl_mirror", offline: bool = True):
    """TorchRL's logger for ``backend`` writing under the run folder (``None`` for
    ``"none"``): ``wandb`` in offline mode unless ``offline=False`` (``wandb sync`` uploads
    it later), ``mlflow`` with a file store in the run folder, ``project`` naming the
    wandb / trackio project."""
    if backend not in LOGGER_BACKENDS:
        raise ValueError(f"logger.backend: one of {list(LOGGER_BACKENDS)}, got {backend!r}")
    if backend == "none":
        return None
    options = {"wandb_kwargs": {"project": project, "offline": offline},
               "trackio_kwargs": {"project": project}}
    name = str(run.path / "mlruns") if backend == "mlflow" else str(run.path)
    return get_logger(backend, logger_name=name, experiment_name=experiment, **options)


class Tracker:
    """Frames, progress bar, logger, evaluation curve and training time of one run.

    Args:
        run: the run folder (the logger writes under it).
        algorithm: name recorded in summary.json and the logger's experiment name.
        env_id: recorded in summary.json.
        total_frames: the progress bar's total.
        evaluate: returns the mean evaluation return of the current policy.
        eval_interval: frames between evaluations.
        logger_backend: one of ``LOGGER_BACKENDS`` (TorchRL's, and ``none``).
        logger_project: the wandb / trackio project.
        logger_offline: wandb's offline mode (the default: no network needed).
        hparams: the run's config, logged once as hyperparameters (flattened).
        frames: frames already done (resume).
        curve: evaluation curve so far (resume).
        progress: show a tqdm bar.
    """

    def __init__(
        self,
        run: RunFolder,
        *,
        algorithm: str,
        env_id: str,
        total_frames: int,
        evaluate: Callable[[], float],
        eval_interval: int,
        logger_backend: str = "csv",
        logger_project: str = "torchrl_mirror",
        logger_offline: bool = True,
        hparams: Mapping | None = None,
        frames: int = 0,
        curve: EvalCurve | None = None,
        progress: bool = True,
    ) -> None:
        self.run, self.algorithm, self.env_id = run, algorithm, env_id
        self.total_frames, self.frames, self.start_frames = total_frames, frames, frames
        self.curve = curve if curve is not None else EvalCurve()
        self._evaluate, self.eval_interval = evaluate, eval_interval
        self.logger = make_logger(logger_backend, run, algorithm.split(" ")[0],
                                  project=logger_project, offline=logger_offline)
        if self.logger is not None and hparams is not None:
            self.logger.log_hparams(flat_hparams(hparams))
        self.progress = tqdm.tqdm(total=total_frames, initial=frames, unit="frames",
                                  disable=not progress)
        self.train_seconds = 0.0
        self._clock: float | None = None
        self._next_eval = (frames // eval_interval + 1) * eval_interval
        self._last_eval_frames: int | None = None
        self.code_version = code_version()  # the code this run started on

    def start(self) -> None:
        """Evaluate at the first frame (unless resumed with a curve) and start the clock."""
        if not self.curve.points:
            self.evaluate()
        self._clock = time.perf_counter()

    def _pause(self) -> None:
        if self._clock is not None:
            self.train_seconds += time.perf_counter() - self._clock
            self._clock = None

    def _resume(self) -> None:
        self._clock = time.perf_counter()

    def evaluate(self) -> float:
        """Evaluate now (time excluded from training) and record it on the curve."""
        running = self._clock is not None
        self._pause()
        mean_return = float(self._evaluate())
        self.curve.add(self.frames, mean_return)
        self._last_eval_frames = self.frames
        self.log({"return": mean_return}, prefix="eval")
        if running:
            self._resume()
        return mean_return

    def update(self, new_frames: int, **postfix: float) -> bool:
        """Count ``new_frames``; evaluate if due. Returns whether it evaluated."""
        self.frames += int(new_frames)
        self.progress.update(int(new_frames))
        if postfix:
            self.progress.set_postfix({k: f"{v:.4g}" for k, v in postfix.items()})
        if self.frames >= self._next_eval:
            self.evaluate()
            while self._next_eval <= self.frames:
                self._next_eval += self.eval_interval
            return True
        return False

    def log(self, metrics: Mapping[str, float], prefix: str = "train") -> None:
        """Scalars to the logger at the current frame count."""
        if self.logger is None:
            return
        for key, value in metrics.items():
            self.logger.log_scalar(f"{prefix}/{key}", float(value), step=self.frames)

    @property
    def next_eval(self) -> int:
        """The frame count at which the next evaluation is due."""
        return self._next_eval

    @property
    def fps(self) -> float:
        return (self.frames - self.start_frames) / max(self.train_seconds, 1e-9)

    def finish(self, title: str | None = None, **extra) -> dict:
        """Stop the clock, evaluate at the last frame if not done, write summary.json
        (``extra`` keys added) and learning_curve.png; return the summary."""
        self._pause()
        self.progress.close()
        if self._last_eval_frames != self.frames:
            self.evaluate()
            self._pause()
        summary = {
            "algorithm": self.algorithm,
            "env": self.env_id,
            "frames": self.frames,
            "wall_s": self.train_seconds,
            "fps": self.fps,
            "final_eval_return": self.curve.final,
            "best_eval_return": self.curve.best,
            "eval_curve": self.curve.points,
            "code_version": self.code_version,
            **extra,
        }
        self.run.write_json("summary.json", summary)
        self.curve.plot(self.run.path / "learning_curve.png",
                        title or f"{self.algorithm} on {self.env_id}")
        if self.logger is not None:  # flush and finish (a wandb run is finalised here)
            self.logger.close()
        return summary
