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
Breakout frames), in less time: on 8 Breakout frames 210×160 → 64×64, one torch thread,
two small matmuls take about 0.7 ms where the chain takes about 1.7–2.0 ms
(``benchmarks/collection_ceiling.py`` measures the effect on the whole pipeline).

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
        scale: multiplies the result; ``1/255`` (the default) maps uint8 frames to [0, 1]
            as ``ToTensorImage`` does.
        flatten: flatten the last two dims, as ``FlattenObservation(-2, -1)``.
        in_keys / out_keys: the image keys (default ``["observation"]``).
    """

    def __init__(self, size: int | Sequence[int], scale: float = 1 / 255,
                 flatten: bool = True, *, in_keys: Sequence[NestedKey] | None = None,
                 out_keys: Sequence[NestedKey] | None = None):
        in_keys = list(in_keys) if in_keys is not None else ["observation"]
        super().__init__(in_keys=in_keys, out_keys=list(out_keys or in_keys))
        h, w = (size, size) if isinstance(size, int) else tuple(size)
        if h < 1 or w < 1:
            raise ValueError(f"LinearResize: size must be ≥ 1, got {size!r}")
        self.size, self.scale, self.flatten = (h, w), float(scale), flatten
        self._weights: dict[tuple, tuple[torch.Tensor, torch.Tensor]] = {}

    def _weights_for(self, frame: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        key = (*frame.shape[-2:], frame.device)
        if key not in self._weights:
            (h, w), (n_h, n_w) = self.size, frame.shape[-2:]
            rows = (interpolation_weights(n_h, h).T * self.scale).to(torch.float32)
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
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        for in_key, out_key in zip(self.in_keys, self.out_keys, strict=True):
            spec = observation_spec[in_key]
            shape = self._apply_transform(torch.zeros(spec.shape[-2:])).shape
            shape = torch.Size([*spec.shape[:-2], *shape])
            # integer frames (uint8 comes as UnboundedDiscrete) and Bounded specs have
            # finite bounds; the weights are non-negative, so bounds map to bounds
            if isinstance(spec, Bounded) or not spec.dtype.is_floating_point:
                low = self._apply_transform(spec.space.low.to(torch.float32))
                high = self._apply_transform(spec.space.high.to(torch.float32))
                new = Bounded(low=low, high=high, shape=shape, dtype=torch.float32,
                              device=spec.device)
            else:
                new = Unbounded(shape=shape, dtype=torch.float32, device=spec.device)
            observation_spec[out_key] = new
        return observation_spec

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(size={self.size}, scale={self.scale:.6g}, "
                f"flatten={self.flatten}, in_keys={self.in_keys})")
