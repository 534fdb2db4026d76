"""`ctco demo`: what it prints is what its runs measured; the plot's trailing mean."""

import json

import numpy as np

import ctco
from ctco import demo
from ctco.training.evaluate import run_episode
from ctco.training.run_log import trailing_mean


def test_the_demos_table_holds_what_its_runs_measured(tmp_path):
    results = demo.run_demo(tmp_path, (50.0, 100.0), minutes=0.5, progress=False)
    assert [r.hz for r in results] == [50.0, 100.0]
    for r in results:
        summary = json.loads((r.run_dir / "summary.json").read_text())
        assert r.final_performance == summary["final_performance"]["mean"]
        model = ctco.CTCO.load(r.run_dir / "model.npz")
        env = ctco.make(demo.TASK, hz=r.hz, seed=0)
        episodes = [run_episode(env, model.deterministic_policy(0), seed=s) for s in demo.STARTS]
        assert r.learned == np.mean([e.discounted_return for e in episodes])
        assert r.decisions_per_second == np.mean([e.decisions_per_second for e in episodes])
    text = demo.table(results, 0.5)
    assert f"| 50 Hz | {results[0].final_performance:.2f} | {results[0].learned:.2f} |" in text
    assert "took 1,500, 3,000 base steps" in text
    assert demo.plot(results, tmp_path).exists()
    again = demo.run_demo(tmp_path, (50.0,), minutes=0.5, progress=False)  # replaces its runs
    assert again[0].learned == results[0].learned


def test_the_trailing_mean_is_the_mean_of_the_last_window():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 10, 50), rng.normal(size=50)
    times, means = trailing_mean(x, y, 2.0)
    assert np.all(np.diff(times) >= 0) and times[0] == x.min() and times[-1] == x.max()
    for t, m in zip(times, means, strict=True):
        inside = (x > t - 2.0) & (x <= t)
        np.testing.assert_allclose(m, y[inside].mean())
