r"""Image resizing as the linear map it is: TorchRL's antialiased bilinear ``Resize``,
applied as two matrix products, with the scaling to [0, 1] and the flatten folded in.

Bilinear interpolation with antialiasing is separable and linear in the pixels: an
H×W frame X becomes

.. math::  Y = A_h \, X \, A_w^\top \,/\, 255,

where :math:`A_h` (h×H) and :math:`A_w` (w×W) hold the interpolation weights along each
axis. :class:`LinearResize` builds :math:`A_h, A_w` once per input size, by resizing the
rows of an identity matrix with ``torch.nn.functional.interpolate(mode="bilinear",
antialias=True)`` (the kernel torchvision's ``resize``, and so TorchRL's ``Resize``, call
on tensors), in float64. Its frames equal ``ToTensorImage → Resize → FlattenObservation``
to float32 rounding (``tests/envs/test_linear_resize.py`` checks 1e-6 on random and on
Breakout frames; on CUDA with TF32 matmuls allowed, ``torch.backends.cuda.matmul.
allow_tf32``, expect about 1e-3 instead), in less time: 8 uint8 frames of Breakout's size,
210×160 → 64×64, one torch thread, take 0.80 ms against 1.77 ms for TorchRL's chain
(``benchmarks/frame_resize_cost.py``; ``benchmarks/collection_ceiling.py`` measures the
effect on the whole collector).

Example:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> frames = torch.randint(0, 256, (2, 210, 160), dtype=torch.uint8)
    >>> td = LinearResize(64, in_keys=["observation"])(TensorDict({"observation": frames}, [2]))
    >>> td["observation"].shape, td["observation"].dtype
    (torch.Size([2, 4096]), torch.float32)
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import Transform

__all__ = ["LinearResize", "interpolation_weights"]


def interpolation_weights(n_in: int, n_out: int) -> torch.Tensor:
    """The n_in × n_out float64 matrix of antialiased bilinear resizing along one axis:
    ``x @ interpolation_weights(len(x), m)`` is ``x`` resized to ``m`` samples."""
    if n_in < 1 or n_out < 1:
        raise ValueError(f"interpolation sizes must be ≥ 1, got {n_in} → {n_out}")
    eye = torch.eye(n_in, dtype=torch.float64)[None, None]  # row i: the unit image e_i
    return F.interpolate(eye, size=(n_in, n_out), mode="bilinear", antialias=True)[0, 0]


class LinearResize(Transform):
    """Resize [..., H, W] images to [..., h·w] float32 (``flatten=True``) or
    [..., h, w], as ``Y = A_h X A_w^T · scale`` (module docstring).

    Args:
        size: ``h`` (square) or ``(h, w)``.
        scale: multiplies the result. ``None`` (the default) does what ``ToTensorImage``
            does: 1/255 for integer frames (uint8 → [0, 1]) and 1 for floating frames.
        flatten: flatten the last two dims, as ``FlattenObservation(-2, -1)``.
        in_keys: the image keys (default ``["observation"]``).
        out_keys: where the resized images go (default: ``in_keys``, in place).
    """

    def __init__(self, size: int | Sequence[int], scale: float | None = None,
                 flatten: bool = True, *, in_keys: Sequence[NestedKey] | None = None,
                 out_keys: Sequence[NestedKey] | None = None):
        in_keys = list(in_keys) if in_keys is not None else ["observation"]
        super().__init__(in_keys=in_keys, out_keys=list(out_keys or in_keys))
        h, w = (size, size) if isinstance(size, int) else tuple(size)
        if h < 1 or w < 1:
            raise ValueError(f"LinearResize: size must be ≥ 1, got {size!r}")
        self.size, self.flatten = (h, w), flatten
        self.scale = None if scale is None else float(scale)
        self._weights: dict[tuple, tuple[torch.Tensor, torch.Tensor]] = {}  # a cache

    def scale_for(self, dtype: torch.dtype) -> float:
        """The factor applied to frames of ``dtype``."""
        if self.scale is not None:
            return self.scale
        return 1.0 if dtype.is_floating_point else 1 / 255

    def _weights_for(self, frame: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        scale = self.scale_for(frame.dtype)
        key = (*frame.shape[-2:], frame.device, scale)
        if key not in self._weights:
            (h, w), (n_h, n_w) = self.size, frame.shape[-2:]
            rows = (interpolation_weights(n_h, h).T * scale).to(torch.float32)
            cols = interpolation_weights(n_w, w).to(torch.float32)
            self._weights[key] = (rows.contiguous().to(frame.device),
                                  cols.contiguous().to(frame.device))
        return self._weights[key]

    def _apply_transform(self, frame: torch.Tensor) -> torch.Tensor:
        if frame.ndim < 2:
            raise ValueError(f"LinearResize: expected [..., H, W] images, got shape "
                             f"{tuple(frame.shape)}")
        rows, cols = self._weights_for(frame)
        out = torch.matmul(rows, frame.to(torch.float32) @ cols)  # A_h (X A_w)
        return out.flatten(-2, -1) if self.flatten else out

    def _reset(self, tensordict: TensorDictBase,
               tensordict_reset: TensorDictBase) -> TensorDictBase:
        # as TorchRL's Resize: a reset that does not return the image passes through
        tolerant = self.missing_tolerance
        self.set_missing_tolerance(True)
        try:
            return self._call(tensordict_reset)
        finally:
            self.set_missing_tolerance(tolerant)

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state["_weights"] = {}  # rebuilt on first use, on the receiver's device
        return state

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        for in_key, out_key in zip(self.in_keys, self.out_keys, strict=True):
            spec = observation_spec[in_key]
            shape = self._apply_transform(torch.zeros(spec.shape[-2:])).shape
            shape = torch.Size([*spec.shape[:-2], *shape])
            # uint8 frames (GymWrapper gives them as UnboundedDiscrete) and Bounded specs
            # have finite bounds; the weights are non-negative, so bounds map to bounds
            if isinstance(spec, Bounded) or spec.dtype == torch.uint8:
                low = self._apply_transform(spec.space.low).to(torch.float32)
                high = self._apply_transform(spec.space.high).to(torch.float32)
                new = Bounded(low=low, high=high, shape=shape, dtype=torch.float32,
                              device=spec.device)
            else:
                new = Unbounded(shape=shape, dtype=torch.float32, device=spec.device)
            observation_spec[out_key] = new
        return observation_spec

    def __repr__(self) -> str:
        scale = "auto" if self.scale is None else f"{self.scale:.6g}"
        return (f"{type(self).__name__}(size={self.size}, scale={scale}, "
                f"flatten={self.flatten}, in_keys={self.in_keys}, out_keys={self.out_keys})")
