"""What the two Atari backends' 64×64 resize kernels do to Breakout's ball.

    bash .ci/venv python benchmarks/resize_kernels.py --steps 400 \\
        --out benchmarks/results/resize_kernels

Both backends render the same grayscale emulator frame (equal pixel for pixel with
sticky actions off, ``tests/envs/test_ale_vector.py``) and resize it to 64×64 with
different kernels: ale-py's C++ resize (``env.backend=ale_vector``) and TorchRL's
antialiased bilinear ``Resize`` (``env.backend=gymnasium``). This steps one copy of each
in lockstep (sticky actions off, the same seed, the same random actions with FIRE every
20th step) and reports, over the steps where the ball is in the open play area (rows
30–55 and columns 4–59 of the 64×64 frame, between the bricks and the paddle, inside the
walls; lit means above 0.02 on [0, 1]):

- the whole frame's mean and largest absolute difference between the backends;
- the ball's peak intensity, its number of lit pixels and its mass (the sum of the
  area's pixels) on each backend.

A brighter, tighter ball on one backend is a difference in what the report's linear
first layer sees. Writes resize_kernels.json (with the commit and the command) and
resize_kernels.md into --out. Reported, never asserted.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import torch

from torchrl_mirror.envs import make_env

sys.path.insert(0, str(Path(__file__).parent))
from protocol import recorded_command, write_result  # noqa: E402
from run import git_commit  # noqa: E402

PLAY_ROWS, PLAY_COLUMNS, LIT = slice(30, 56), slice(4, 60), 0.02
FIRE, FIRE_EVERY = 1, 20


def lockstep_frames(steps: int, seed: int):
    """Yield (native, gymnasium) 64×64 frames after each of ``steps`` lockstep steps."""
    options = {"seed": seed, "repeat_action_probability": 0.0}
    native = make_env("ALE/Breakout-v5", 1, backend="ale_vector", emulator_threads=1,
                      **options)
    gymnasium = make_env("ALE/Breakout-v5", 1, **options)
    td_n, td_g = native.reset(), gymnasium.reset()
    generator = torch.Generator().manual_seed(seed)
    actions = native.action_spec.shape[-1]
    for step in range(steps):
        index = torch.randint(actions, (1,), generator=generator)
        if step % FIRE_EVERY == 0:
            index[:] = FIRE
        action = torch.nn.functional.one_hot(index, actions)
        td_n["action"], td_g["action"] = action, action.clone()
        out_n, td_n = native.step_and_maybe_reset(td_n)
        out_g, td_g = gymnasium.step_and_maybe_reset(td_g)
        yield (out_n["next", "observation"].reshape(64, 64),
               out_g["next", "observation"].reshape(64, 64))


def ball(frame: torch.Tensor) -> dict[str, float]:
    """The open play area's peak, lit pixels and mass."""
    area = frame[PLAY_ROWS, PLAY_COLUMNS]
    return {"peak": area.max().item(), "lit_pixels": (area > LIT).sum().item(),
            "mass": area.sum().item()}


def measure(steps: int, seed: int) -> dict:
    differences, balls = {"mean": [], "max": []}, {"ale_vector": [], "gymnasium": []}
    for native, gymnasium in lockstep_frames(steps, seed):
        gap = (native - gymnasium).abs()
        differences["mean"].append(gap.mean().item())
        differences["max"].append(gap.max().item())
        n, g = ball(native), ball(gymnasium)
        if max(n["peak"], g["peak"]) > LIT:  # the ball is in the open on either
            balls["ale_vector"].append(n)
            balls["gymnasium"].append(g)
    summary = {backend: {key: statistics.fmean(b[key] for b in frames) if frames else None
                         for key in ("peak", "lit_pixels", "mass")}
               for backend, frames in balls.items()}
    return {"steps": steps, "seed": seed, "ball_frames": len(balls["ale_vector"]),
            "frame_difference": {"mean": statistics.fmean(differences["mean"]),
                                 "max": max(differences["max"])},
            "ball": summary}


def to_markdown(result: dict) -> str:
    d, b = result["frame_difference"], result["ball"]
    lines = ["# Breakout's ball under the two backends' 64×64 resize kernels", "",
             f"{result['steps']} lockstep steps, seed {result['seed']}, sticky actions off; "
             f"the ball in the open on {result['ball_frames']} of them; commit "
             f"{result['commit']}.", "",
             f"Whole frame, |native − gymnasium|: mean {d['mean']:.4f}, max {d['max']:.3f}.",
             "", "| backend (kernel) | ball peak | lit pixels | mass |", "|---|---|---|---|"]
    names = {"ale_vector": "native (ale-py C++)",
             "gymnasium": "gymnasium (TorchRL antialiased bilinear)"}
    for backend, name in names.items():
        s = b[backend]
        if s["peak"] is None:
            lines.append(f"| {name} | — | — | — |")
        else:
            lines.append(f"| {name} | {s['peak']:.3f} | {s['lit_pixels']:.2f} | "
                         f"{s['mass']:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.steps < 1:
        print(f"error: --steps: must be ≥ 1, got {args.steps}", file=sys.stderr)
        raise SystemExit(2)
    torch.set_num_threads(1)
    result = {"commit": git_commit(), "command": recorded_command(Path(__file__).name, argv),
              **measure(args.steps, args.seed)}
    write_result(args.out, "resize_kernels", result, to_markdown(result))
    return result


if __name__ == "__main__":
    main()
