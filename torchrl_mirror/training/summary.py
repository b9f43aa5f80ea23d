"""The evaluation curve of a run, its thresholds, summary.json and the learning-curve PNG.

Protocol (shared/PEERS.md): report frames-to-threshold both as the first evaluation at or
above the threshold and as the frame from which every later evaluation stays at or above.

Example:
    >>> frames_to_threshold([(0, 10.0), (5000, 480.0), (10000, 400.0), (15000, 500.0)], 475)
    (5000, 15000)
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["EvalCurve", "frames_to_threshold"]


def frames_to_threshold(
    curve: list[tuple[int, float]], threshold: float
) -> tuple[int | None, int | None]:
    """(first frame with return ≥ threshold, frame from which all later ones are ≥)."""
    first = next((f for f, r in curve if r >= threshold), None)
    stable = None
    for frame, ret in reversed(curve):
        if ret < threshold:
            break
        stable = frame
    return first, stable


@dataclass
class EvalCurve:
    """(frames, mean eval return) pairs of one run."""

    points: list[tuple[int, float]] = field(default_factory=list)

    def add(self, frames: int, mean_return: float) -> None:
        self.points.append((int(frames), float(mean_return)))

    @property
    def final(self) -> float | None:
        return self.points[-1][1] if self.points else None

    @property
    def best(self) -> float | None:
        return max(r for _, r in self.points) if self.points else None

    def plot(self, path, title: str) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5, 3.5))
        if self.points:
            frames, returns = zip(*self.points, strict=True)
            ax.plot(frames, returns, marker="o", ms=3)
        ax.set(xlabel="environment frames", ylabel="mean evaluation return", title=title)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
