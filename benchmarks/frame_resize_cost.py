"""Cost of turning one batched step's ALE grayscale frames into the report's 64×64 vectors:
TorchRL's ToTensorImage → Resize → FlattenObservation against LinearResize.

    bash .ci/venv python benchmarks/frame_resize_cost.py
    bash .ci/venv python benchmarks/frame_resize_cost.py --frames 16 --repeats 500

Both chains run as TorchRL transforms on a TensorDict of ``--frames`` uint8 frames 210×160
(Breakout's grayscale screen; ``config_atari`` steps 8 copies), one torch thread. Each
figure is the median over ``--rounds`` rounds of the mean of ``--repeats`` calls, the two
chains timed in turn within each round; the largest gap between their outputs is
reported beside the times. Writes benchmarks/results/frame_resize_cost.{json,md}.
Reported, never asserted.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from datetime import date
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.envs import Compose, FlattenObservation, Resize, ToTensorImage

from torchrl_mirror.envs.linear_resize import LinearResize

sys.path.insert(0, str(Path(__file__).parent))
from protocol import recorded_command  # noqa: E402


def mean_call_s(fn, repeats: int) -> float:
    fn()  # warm-up (LinearResize builds its weights on the first call)
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--size", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    gen = torch.Generator().manual_seed(0)
    frames = torch.randint(0, 256, (args.frames, 210, 160), dtype=torch.uint8, generator=gen)
    keys = {"in_keys": ["observation"]}
    chains = {
        "TorchRL ToTensorImage → Resize → FlattenObservation": Compose(
            ToTensorImage(shape_tolerant=True, **keys), Resize(args.size, args.size, **keys),
            FlattenObservation(-2, -1, **keys)),
        "LinearResize": LinearResize(args.size, **keys),
    }

    def run(chain):
        return chain(TensorDict({"observation": frames}, [args.frames]))["observation"]

    times = {name: [] for name in chains}
    for _ in range(args.rounds):
        for name, chain in chains.items():
            times[name].append(mean_call_s(lambda c=chain: run(c), args.repeats))
    ref, ours = (run(c) for c in chains.values())
    (ref_name, ref_t), (our_name, our_t) = ((n, statistics.median(t)) for n, t in times.items())
    result = {
        "date": str(date.today()), "machine": platform.processor() or platform.machine(),
        "torch": torch.__version__, "threads": 1, "frames": args.frames,
        "frame_shape": [210, 160], "size": args.size, "repeats": args.repeats,
        "rounds": args.rounds, "ms": {n: 1e3 * statistics.median(t) for n, t in times.items()},
        "samples_ms": {n: [1e3 * x for x in t] for n, t in times.items()},
        "speedup": ref_t / our_t, "max_gap_grey_levels": float((ours - ref).abs().max() * 255),
        "command": recorded_command("frame_resize_cost.py",
                                    sys.argv[1:] if argv is None else argv),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "frame_resize_cost.json").write_text(json.dumps(result, indent=1) + "\n")
    md = (f"Frame resizing, {args.frames} uint8 frames 210×160 → {args.size}×{args.size} "
          f"float32 in [0, 1], flattened; one torch thread, {result['machine']}, torch "
          f"{result['torch']}, {result['date']}; median of {args.rounds} rounds × "
          f"{args.repeats} calls (`{result['command']}`).\n\n"
          "| transforms | ms per batched step |\n|---|---|\n"
          f"| {ref_name} | {result['ms'][ref_name]:.3f} |\n"
          f"| {our_name} | {result['ms'][our_name]:.3f} |\n\n"
          f"LinearResize is {result['speedup']:.2f}× faster; the two outputs differ by at "
          f"most {result['max_gap_grey_levels']:.1e} grey levels.\n")
    (args.out / "frame_resize_cost.md").write_text(md)
    print(md)
    return result


if __name__ == "__main__":
    main()
