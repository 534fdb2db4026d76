"""The measurements behind `ctco bench` (`ctco.experiments.bench` writes them into tables):
the machine's float32 matrix-multiply rate, gradient updates per second of ctco's learners and
of Stable-Baselines3's and SBX's SAC, wall seconds per task-minute of whole runs, peak memory,
and decision latency. Each returns numbers; benchmarks/ scripts use them directly."""

from __future__ import annotations

import importlib
import importlib.util
import json
import resource
import subprocess
import sys
import time
from typing import Any

import numpy as np

CYCLE_TIMES = {"500 Hz": 0.002, "100 Hz": 0.010}
WALL_TASK = "cheetah"
UPDATE_RATE = 50.0
BATCH = 256
HIDDEN = (256, 256)


def installed(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


# --------------------------------------------------------------------------- machine's limit
def matmul_rate(n: int = 256, batch: int = 256, repeats: int = 256) -> float:
    """float32 FLOP/s of chained ``(batch x n) @ (n x n)`` products, the networks' layer shape."""
    import jax
    import jax.numpy as jnp

    w = jnp.full((n, n), 1.0 / n, jnp.float32)

    @jax.jit
    def chain(a: jax.Array) -> jax.Array:
        for _ in range(16):
            a = jnp.tanh(a @ w)
        return a

    a = chain(jnp.ones((batch, n), jnp.float32)).block_until_ready()
    best = np.inf
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats // 16):
            a = chain(a)
        a.block_until_ready()
        best = min(best, time.perf_counter() - start)
    return 2.0 * batch * n * n * (repeats // 16) * 16 / best


# ------------------------------------------------------------------------------- ctco learner
def filled_agent(
    agent: str,
    task: Any,
    hz: float,
    seeds: int,
    rows: int = 600,
    batch: int = BATCH,
    hidden: tuple[int, ...] = HIDDEN,
) -> Any:
    """An off-policy ctco agent whose replay holds ``rows`` random decisions per seed
    (``task``: a task name or a function of the seed, as the agents take it)."""
    from ctco.agents import AGENTS
    from ctco.core.timing import gamma_step
    from ctco.envs.executor import execute

    model: Any = AGENTS[agent](
        task, hz=hz, seeds=list(range(seeds)), batch_size=batch, hidden=hidden
    )
    gamma = gamma_step(model.dt)
    for s, env in enumerate(model.envs):
        obs = env.reset()[0]
        rng = np.random.default_rng(s)
        for _ in range(rows):
            decision = model.random_decision(rng)
            segment = execute(env, decision, gamma)
            model.observe(s, obs, decision, segment)
            obs = segment.observation if not segment.episode_over else env.reset()[0]
    return model


def flops_per_update(model: Any) -> float:
    """XLA's count of floating-point operations of one compiled update of one seed."""
    import jax
    import jax.numpy as jnp

    state = jax.tree.map(lambda x: x[0], model.state)
    batch = {k: jnp.asarray(v[0, :BATCH]) for k, v in model.replay.data.items()}
    analysis: Any = jax.jit(model.update_step).lower(state, batch).compile().cost_analysis()
    if isinstance(analysis, list):
        analysis = analysis[0]
    return float(analysis["flops"])


def ctco_updates_per_second(model: Any, updates: int, chunk: int = 16) -> float:
    """Seed-updates per second through the agent's ``update`` (sampling included)."""
    import jax

    owed = np.full(model.population, chunk)
    model.update(owed)  # compiles
    jax.block_until_ready(model.state)
    calls = max(1, updates // chunk)
    start = time.perf_counter()
    for _ in range(calls):
        model.update(owed)
    jax.block_until_ready(model.state)
    return model.population * chunk * calls / (time.perf_counter() - start)


# ---------------------------------------------------------------------------- SB3 and SBX SAC
def sb3_style_sac(library: str, env: Any, **kwargs: Any) -> Any:
    """SB3's or SBX's SAC with ctco's network sizes, batch and temperature settings."""
    module = importlib.import_module("stable_baselines3" if library == "sb3" else "sbx")
    extra = {"device": "cpu"} if library == "sb3" else {}
    return module.SAC(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": list(HIDDEN)},
        batch_size=BATCH,
        learning_rate=3e-4,
        tau=0.005,
        ent_coef="auto",
        verbose=0,
        seed=0,
        **extra,
        **kwargs,
    )


def filled_library_sac(library: str) -> Any:
    """SB3's or SBX's SAC (`sb3_style_sac`) with 1,000 random cheetah transitions in its replay."""
    from stable_baselines3.common.logger import configure

    from ctco.envs import make

    env = make(WALL_TASK, hz=50, seed=0)
    model = sb3_style_sac(library, env, learning_starts=0, buffer_size=10_000)
    model.set_logger(configure(None, [""]))
    obs, _ = env.reset(seed=0)
    for _ in range(1000):
        action = env.action_space.sample().astype(np.float64)
        nxt, reward, terminated, truncated, info = env.step(action)
        model.replay_buffer.add(
            obs[None], nxt[None], action[None], np.array([reward]), np.array([terminated]), [info]
        )
        obs = env.reset()[0] if terminated or truncated else nxt
    return model


def library_train_rate(model: Any, updates: int, per_call: int) -> float:
    """Gradient updates per second of ``model.train(gradient_steps=per_call)`` calls (SBX
    compiles its update loop for each number of gradient steps: one call warms it up)."""
    model.train(gradient_steps=per_call, batch_size=BATCH)
    calls = max(1, updates // per_call)
    start = time.perf_counter()
    for _ in range(calls):
        model.train(gradient_steps=per_call, batch_size=BATCH)
    return calls * per_call / (time.perf_counter() - start)


def library_updates_per_second(library: str, updates: int) -> float:
    """Gradient updates per second of ``model.train`` on a replay of random transitions."""
    model = filled_library_sac(library)
    return library_train_rate(model, updates, updates if library == "sbx" else 20)


# ------------------------------------------------------------------------- wall per task-min
def ctco_wall_per_task_minute(
    agent: str,
    hz: float,
    measure_seconds: float,
    task: str = WALL_TASK,
    settings: dict[str, Any] | None = None,
) -> float:
    """Wall seconds per task-minute of ``ctco train``, measured from the first decision after
    learning has started until ``measure_seconds`` of task time later (``settings``: the
    agent's, by default the comparison's batch and network sizes)."""
    from ctco.agents import AGENTS

    chosen = {"batch_size": BATCH, "hidden": HIDDEN} if settings is None else settings
    model: Any = AGENTS[agent](task, hz=hz, seed=0, **chosen)
    marks: list[tuple[float, float]] = []

    def stop_when_measured(event: dict[str, Any]) -> bool:
        if event["kind"] != "decision" or event["row"]["updates"] == 0:
            return True
        marks.append((float(event["row"]["task_seconds"]), time.perf_counter()))
        return marks[-1][0] - marks[0][0] < measure_seconds

    model.learn(
        1e6, eval_every=None, checkpoint_every=None, progress=False, callback=stop_when_measured
    )
    (t0, w0), (t1, w1) = marks[0], marks[-1]
    return 60.0 * (w1 - w0) / (t1 - t0)


def sb3_wall_per_task_minute(hz: float, measure_seconds: float) -> float:
    """The same for SB3's SAC with 50 gradient updates per task second: one update every
    ``hz / 50`` environment steps, learning from the first 256 transitions on."""
    from stable_baselines3.common.callbacks import BaseCallback

    from ctco.envs import make

    env = make(WALL_TASK, hz=hz, seed=0)
    every = max(1, round(hz / UPDATE_RATE))
    model = sb3_style_sac(
        "sb3",
        env,
        learning_starts=BATCH,
        train_freq=(every, "step"),
        gradient_steps=1,
        buffer_size=1_000_000,
    )
    measured_steps = round(measure_seconds * hz)

    class Clock(BaseCallback):
        start: float = 0.0
        end: float = 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps == 2 * BATCH:  # learning runs since 256 steps
                self.start = time.perf_counter()
            if self.num_timesteps == 2 * BATCH + measured_steps:
                self.end = time.perf_counter()
                return False
            return True

    clock = Clock()
    model.learn(total_timesteps=2 * BATCH + measured_steps + 1, callback=clock)
    return 60.0 * (clock.end - clock.start) / measure_seconds


# ------------------------------------------------------------------------------------ memory
def memory_probe(agent: str, hz: float, seconds: float) -> dict[str, float]:
    """Runs in a child process: peak RSS before and after ``seconds`` of training at ``hz``."""
    from ctco.agents import AGENTS

    model: Any = AGENTS[agent](WALL_TASK, hz=hz, seed=0, batch_size=BATCH, hidden=HIDDEN)
    before = _peak_rss_bytes()
    model.learn(seconds, eval_every=None, checkpoint_every=None, progress=False)
    return {
        "rss_start": before,
        "rss_end": _peak_rss_bytes(),
        "rows": float(model.replay.size[0]),
        "bytes_per_row": float(model.replay.nbytes_per_row),
        "capacity": float(model.replay.capacity),
        "seconds": seconds,
    }


def _peak_rss_bytes() -> float:
    """This process's peak resident memory. On Linux from ``VmHWM``: ``ru_maxrss`` of a child
    process started by ``subprocess`` also counts the parent's memory at the time of the fork."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    scale = 1.0 if sys.platform == "darwin" else 1024.0  # bytes on macOS, KiB elsewhere
    return float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * scale


def memory_of_long_run(agent: str, hz: float, seconds: float, minutes: float = 400.0) -> dict:
    """Peak memory of a ``minutes``-long run, extrapolated from a ``seconds``-long one run in a
    fresh process (see `extrapolate_peak`)."""
    code = (
        "import json, sys; from ctco.experiments.speed import memory_probe; "
        f"print(json.dumps(memory_probe({agent!r}, {hz!r}, {seconds!r})))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return extrapolate_peak(json.loads(done.stdout.strip().splitlines()[-1]), minutes)


def extrapolate_peak(probe: dict[str, float], minutes: float) -> dict[str, float]:
    """``peak(T) = peak(t) + bytes_per_row * (min(rows(T), capacity) - rows(t))`` with
    ``rows(T) = rows(t) * T / t``: decisions per task second stay about the same, and the
    replay's rows cost memory only once written."""
    rows_long = min(probe["rows"] * minutes * 60.0 / probe["seconds"], probe["capacity"])
    peak = probe["rss_end"] + probe["bytes_per_row"] * (rows_long - probe["rows"])
    return {**probe, "rows_long": rows_long, "peak_long": peak}


# ----------------------------------------------------------------------------------- latency
def predict_latency(agent: str, calls: int) -> tuple[float, float]:
    """p50 and p99 seconds of ``predict_option(obs)`` on one observation (deterministic)."""
    from ctco.agents import AGENTS

    model: Any = AGENTS[agent](WALL_TASK, hz=100, seed=0, batch_size=BATCH, hidden=HIDDEN)
    obs = model.envs[0].reset(seed=0)[0]
    for _ in range(20):
        model.predict_option(obs)
    times = np.empty(calls)
    for i in range(calls):
        start = time.perf_counter()
        model.predict_option(obs)
        times[i] = time.perf_counter() - start
    return float(np.percentile(times, 50)), float(np.percentile(times, 99))


def cpu_microseconds(fn: Any, calls: int = 2000, windows: int = 5) -> float:
    """CPU microseconds per call of ``fn()``, the best of ``windows`` windows of ``calls``."""
    fn()
    best = np.inf
    for _ in range(windows):
        start = time.process_time()
        for _ in range(calls):
            fn()
        best = min(best, (time.process_time() - start) / calls)
    return float(best * 1e6)


def numpy_sac_actor(model: Any) -> Any:
    """SAC's deterministic policy of seed 0 in numpy, on its actor's parameters now: the ReLU
    torso, the mean half of the last layer, ``tanh`` into the action box. What a numpy actor
    would cost, and (tested) the compiled policy's numbers."""
    import jax

    leaves = [np.asarray(leaf)[0] for leaf in jax.tree_util.tree_leaves(model.state.actor)]
    biases, kernels = leaves[0::2], leaves[1::2]  # per Dense layer: bias, then kernel
    scale = 0.5 * (model.action_high - model.action_low)
    centre = 0.5 * (model.action_high + model.action_low)

    def action(obs: np.ndarray) -> np.ndarray:
        h = np.asarray(obs, np.float32)
        for kernel, bias in zip(kernels[:-1], biases[:-1], strict=True):
            h = np.maximum(h @ kernel + bias, 0.0)
        mean = (h @ kernels[-1] + biases[-1])[: model.action_dim]
        return np.asarray(scale * np.tanh(mean) + centre)

    return action


def policy_call_parts(model: Any) -> dict[str, float]:
    """CPU microseconds of a SAC agent's policy call as a training decision makes it (one
    observation of every seed), of JAX's dispatch of the same arguments alone (a compiled
    program that returns the observation), and of `numpy_sac_actor`'s forward pass."""
    import jax

    obs = np.zeros((model.population, model.obs_dim), np.float32)
    actor, keys, counts = model.state.actor, model._act_keys, np.asarray(model.decisions)
    dispatch = jax.jit(lambda a, o, k, c: o)
    numpy_actor = numpy_sac_actor(model)
    return {
        "call": cpu_microseconds(lambda: model._policy_params(obs, False)),
        "dispatch": cpu_microseconds(lambda: dispatch(actor, obs, keys, counts)),
        "numpy_forward": cpu_microseconds(lambda: numpy_actor(obs[0])),
    }


def image_actor_latency(calls: int, height: int = 60, width: int = 80) -> tuple[float, float]:
    """p50 and p99 seconds of an image policy's forward pass on one new uint8 image and 14
    joint readings (the visual reacher's observation): `ImageEncoder` (4 convolutions of 32
    channels, spatial softmax), then 256x256 Gaussian heads for 7 joint velocities."""
    import jax
    import jax.numpy as jnp

    from ctco.agents.networks import GaussianHeads, ImageEncoder

    encoder, heads = ImageEncoder(), GaussianHeads(HIDDEN, 7)
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (1, height, width, 3), dtype=np.uint8)
    joints = np.zeros((1, 14), np.float32)
    key = jax.random.PRNGKey(0)
    enc_params = encoder.init(key, jnp.asarray(image))
    head_params = heads.init(key, jnp.zeros((1, 2 * encoder.channels + 14)))

    @jax.jit
    def act(image: jax.Array, joints: jax.Array) -> jax.Array:
        keypoints: Any = encoder.apply(enc_params, image)
        mean: Any = heads.apply(head_params, jnp.concatenate([keypoints, joints], axis=-1))[0]
        return jnp.tanh(mean)

    for _ in range(20):
        np.asarray(act(image, joints))
    times = np.empty(calls)
    for i in range(calls):
        image = rng.integers(0, 256, (1, height, width, 3), dtype=np.uint8)
        start = time.perf_counter()
        np.asarray(act(image, joints))
        times[i] = time.perf_counter() - start
    return float(np.percentile(times, 50)), float(np.percentile(times, 99))


def backend() -> str:
    """JAX's default backend (``cpu``, ``gpu``, ...): where every learner of the run computes."""
    import jax

    return str(jax.default_backend())
