"""benchmarks/gpu.py, the GPU check that runs where a GPU is lent: its synthetic task, its
table, and one tiny measurement, so that the script works when its few minutes come."""

import importlib.util
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def gpu():
    spec = importlib.util.spec_from_file_location("gpu_check", ROOT / "benchmarks" / "gpu.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_synthetic_point_mass_integrates_the_force_and_rewards_the_target(gpu):
    env = gpu.SyntheticPointMass(dt=0.02)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4,) and np.all(np.abs(obs[:2]) <= 0.3) and np.all(obs[2:] == 0)
    env.state = np.zeros(4)
    obs, reward, *_ = env.step(np.array([1.0, 0.0]))
    assert obs[2] == pytest.approx(0.02) and obs[0] == pytest.approx(0.02 * 0.02)
    assert reward == 1.0  # within 2 cm of the origin
    env.state = np.array([0.1, 0.0, 0.0, 0.0])
    assert env.step(np.zeros(2))[1] == 0.0


def test_the_table_has_a_column_per_device_their_ratio_and_dashes_for_what_was_not_run(gpu):
    rates = {("ctco", 1, 0): 900.0, ("ctco", 1, 1): 300.0, ("sac", 1, 0): 1000.0}
    walls = {0: (0.5, 0.25)}
    sizes = {"hidden": (256, 256), "batch": 256}
    lines = gpu.table(
        rates, walls, ["gpu (H100)", "cpu (cpu)"], (1,), sizes, (30, 2.0), "point_mass", False
    )
    text = "\n".join(lines)
    assert "| learner | S | gpu (H100) | cpu (cpu) | GPU / CPU |" in text
    assert "| CTCO | 1 | 900 | 300 | 3.0x |" in text
    assert "| SAC | 1 | 1,000 | - | - |" in text
    assert "| in all | 0.500 | - |" in text and "| second half | 0.250 | - |" in text
    assert "not measured, the run's time was up" in text


def test_a_tiny_learner_measurement_counts_seed_updates(gpu):
    sizes = {"rows": 20, "batch": 8, "hidden": (8, 8), "chunk": 4}
    assert gpu.learner_rate("sac", 2, sizes, seconds=0.05) > 0
