"""The GPU check: ctco's learners on a GPU and on the same machine's CPU, in one run.

    python benchmarks/gpu.py --save gpu.md          # on the GPU machine (under 8 minutes)
    python benchmarks/gpu.py --publish gpu.md       # here: gpu.md into docs/benchmarks.md
    python benchmarks/gpu.py --tiny                 # tiny sizes, to check the script on a CPU

Measures, on every device JAX sees (the GPU, then the CPU of the same machine):

- seed-updates per second of the CTCO and SAC learners (256x256 networks, batch 256, the
  agent's own ``update``: replay sampling included) for populations of S = 1, 8, 30, 64 seeds;
- wall seconds per task-second of a 30-seed CTCO population trained for 2 task-minutes, in all
  and over its second minute (once learning runs everywhere).

It needs JAX, flax, optax, numpy and gymnasium, not MuJoCo: a machine without MuJoCo trains on
`SyntheticPointMass` (a numpy double integrator with point_mass's 4 observations and 2 actions,
so the learner's work per update is point_mass's); with MuJoCo it is point_mass itself. The
table says which.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src"))  # a machine where ctco is not installed (the GPU one)

import gymnasium  # noqa: E402

BLOCK = "gpu-check"


class SyntheticPointMass(gymnasium.Env):
    """A planar mass pushed by a force in [-1, 1]^2: observations (x, y, vx, vy), reward rate 1
    within 2 cm of the origin; the learner's shapes of point_mass without its physics engine."""

    observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (4,), np.float64)
    action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self.state = np.zeros(4)

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.state = np.concatenate([self.np_random.uniform(-0.3, 0.3, 2), np.zeros(2)])
        return self.state.copy(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        pos, vel = self.state[:2], self.state[2:]
        vel = vel + self.dt * (np.clip(action, -1, 1) - 0.5 * vel)
        pos = np.clip(pos + self.dt * vel, -0.3, 0.3)
        self.state = np.concatenate([pos, vel])
        return self.state.copy(), float(np.linalg.norm(pos) < 0.02), False, False, {}


def task(hz: float) -> tuple[Any, str]:
    """point_mass where MuJoCo is installed, else the synthetic one (a function of the seed)."""
    from ctco.experiments.speed import installed

    if installed("mujoco") and installed("dm_control"):
        return "point_mass", "point_mass"
    import ctco

    def make(seed: int) -> Any:
        env = SyntheticPointMass(1.0 / hz)
        return ctco.TimedEnv(env, episode_seconds=20.0, seed=seed, name="synthetic_point_mass")

    return make, "SyntheticPointMass (numpy, point_mass's shapes)"


def learner_rate(agent: str, seeds: int, sizes: dict[str, Any], seconds: float) -> float:
    """Seed-updates per second of ``agent``'s learner for a population of ``seeds`` (after
    compiling), measured over at least ``seconds`` of wall time."""
    import jax

    from ctco.experiments.speed import filled_agent

    env, _ = task(50.0)
    model = filled_agent(
        agent, env, 50.0, seeds, rows=sizes["rows"], batch=sizes["batch"], hidden=sizes["hidden"]
    )
    chunk = sizes["chunk"]
    owed = np.full(seeds, chunk)
    model.update(owed)  # compiles
    jax.block_until_ready(model.state)
    calls, start = 0, time.perf_counter()
    while calls < 2 or time.perf_counter() - start < seconds:
        model.update(owed)
        calls += 1
        if calls % 4 == 0:
            jax.block_until_ready(model.state)
    jax.block_until_ready(model.state)
    return seeds * chunk * calls / (time.perf_counter() - start)


def population_wall(seeds: int, minutes: float, sizes: dict[str, Any]) -> tuple[float, float]:
    """Wall seconds per task-second of a CTCO population: over the whole run (compilation
    included) and over its second half."""
    import ctco

    env, _ = task(50.0)
    model = ctco.CTCO(env, hz=50.0, seeds=list(range(seeds)), **sizes["ctco"])
    budget = minutes * 60.0
    start = time.perf_counter()
    result = model.learn(budget, eval_every=None, checkpoint_every=None, progress=False)
    total = time.perf_counter() - start
    t, wall = result.episodes["task_seconds"], result.episodes["wall_seconds"]
    half = wall[t <= budget / 2 + 1e-9].max() if (t <= budget / 2 + 1e-9).any() else 0.0
    return total / budget, (wall.max() - half) / (budget / 2)


def measure(tiny: bool, say: Any = print, budget_seconds: float = 420.0) -> list[str]:
    """Every measurement that fits in ``budget_seconds`` (the GPU's first); the rest are
    named as not measured."""
    import jax

    sizes: dict[str, Any] = (
        {
            "rows": 40,
            "batch": 8,
            "hidden": (16, 16),
            "chunk": 4,
            "ctco": {"hidden": (16, 16), "batch_size": 8},
        }
        if tiny
        else {"rows": 300, "batch": 256, "hidden": (256, 256), "chunk": 16, "ctco": {}}
    )
    populations = (1, 2) if tiny else (1, 8, 30, 64)
    pop_seeds, pop_minutes = (2, 0.5) if tiny else (30, 2.0)
    seconds = 0.2 if tiny else 3.0
    devices = [jax.devices()[0]]
    if devices[0].platform != "cpu":
        devices.append(jax.devices("cpu")[0])
    names = [f"{d.platform} ({d.device_kind})" for d in devices]
    start = time.perf_counter()

    def in_time() -> bool:
        return time.perf_counter() - start < budget_seconds

    rates: dict[tuple[str, int, int], float] = {}
    walls: dict[int, tuple[float, float]] = {}
    for i, device in enumerate(devices):
        with jax.default_device(device):
            for agent in ("ctco", "sac"):
                for s in populations:
                    if in_time():
                        rates[(agent, s, i)] = learner_rate(agent, s, sizes, seconds)
                        say(f"{names[i]}: {agent} S={s}: {rates[(agent, s, i)]:.0f} updates/s")
            if in_time():
                walls[i] = population_wall(pop_seeds, pop_minutes, sizes)
                say(f"{names[i]}: {pop_seeds}-seed CTCO: {walls[i][0]:.3f} wall s per task-s")
    _, task_name = task(50.0)
    return table(rates, walls, names, populations, sizes, (pop_seeds, pop_minutes), task_name, tiny)


def table(
    rates: dict[tuple[str, int, int], float],
    walls: dict[int, tuple[float, float]],
    names: list[str],
    populations: tuple[int, ...],
    sizes: dict[str, Any],
    population: tuple[int, float],
    task_name: str,
    tiny: bool,
) -> list[str]:
    """The block's markdown: a column per device (the first the GPU), with GPU / CPU ratios
    where there are two, and '-' for what was not measured."""
    import jax

    pop_seeds, pop_minutes = population
    complete = len(rates) == 2 * len(populations) * len(names) and len(walls) == len(names)
    skipped = "" if complete else " ('-': not measured, the run's time was up)"
    two = len(names) > 1
    lines = [
        f"Measured {datetime.date.today().isoformat()} on {platform.node() or 'this machine'} "
        f"({os.cpu_count()} cores; jax {jax.__version__}; {', '.join(names)}), "
        f"{'tiny sizes (a check of the script, not a measurement)' if tiny else 'full sizes'}: "
        f"learners on {task_name}{skipped}. `python benchmarks/gpu.py{' --tiny' if tiny else ''}`.",
        "",
        "Seed-updates per second (the agent's `update`, replay sampling included; "
        f"networks {'x'.join(map(str, sizes['hidden']))}, batch {sizes['batch']}):",
        "",
        "| learner | S | " + " | ".join(names) + (" | GPU / CPU |" if two else " |"),
        "|---|---:|" + "---:|" * (len(names) + two),
    ]
    for agent in ("ctco", "sac"):
        for s in populations:
            got = [rates.get((agent, s, i)) for i in range(len(names))]
            cells = ["-" if r is None else f"{r:,.0f}" for r in got]
            if two:
                first, second = got[0], got[1]
                cells.append("-" if first is None or second is None else f"{first / second:.1f}x")
            lines.append(f"| {agent.upper()} | {s} | " + " | ".join(cells) + " |")

    def wall_cells(j: int) -> str:
        return " | ".join(f"{walls[i][j]:.3f}" if i in walls else "-" for i in range(len(names)))

    lines += [
        "",
        f"A {pop_seeds}-seed CTCO population, {pop_minutes:g} task-minutes, wall seconds per "
        "task-second (in all, compilation included | over the second half):",
        "",
        "| | " + " | ".join(names) + " |",
        "|---|" + "---:|" * len(names),
        f"| in all | {wall_cells(0)} |",
        f"| second half | {wall_cells(1)} |",
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tiny", action="store_true", help="tiny sizes: a check of the script")
    parser.add_argument("--save", help="write the block's text to this file")
    parser.add_argument("--publish", help="put a saved block into docs/benchmarks.md")
    args = parser.parse_args(argv)
    if args.publish:
        from _docs import replace_block

        text = Path(args.publish).read_text().rstrip("\n")
        print(f"wrote {replace_block('benchmarks.md', BLOCK, text)}")
        return 0
    lines = measure(args.tiny)
    text = "\n".join(lines) + "\n"
    print(text)
    if args.save:
        Path(args.save).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
