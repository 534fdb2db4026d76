"""`ctco report`: final performance and its interval from a sweep's episodes, next to the thesis."""

import csv
import json
import re

import numpy as np
import pytest

from ctco.experiments.plots import plot_sensitivity_grid, sensitivity_grid
from ctco.experiments.report import write_report
from ctco.experiments.results import load_results
from ctco.experiments.specs import RunSpec
from ctco.experiments.tables import (
    cost_tables,
    iqm_tables,
    means_agree,
    seed_rows,
    sensitivity_cells,
    sensitivity_tables,
)
from ctco.training.run_log import EPISODE_COLUMNS


def fake_sweep(root, finals, minutes=1.0, settings=None, beta_h_ends=None):
    """One CTCO run (Table 5.1's beta_h 0.005, N_RBF 3 at 50 Hz, or ``settings``) whose seeds
    end with the given returns; earlier episodes return 9.0, outside the final 10% and so
    never counted. ``beta_h_ends``: a learned beta_h's column, 0.005 until each seed's last
    episode, then its value there."""
    label = "ctco " + " ".join(f"{k}={v}" for k, v in settings or ())
    if settings is None:
        settings, label = (("beta_h", 0.005), ("n_rbf", 3)), "ctco beta_h=0.005 N_RBF=3"
    spec = RunSpec("ctco", "point_mass", 50.0, tuple(range(len(finals))), minutes, settings, label)
    (root / "sweep.json").write_text(json.dumps({spec.folder: spec.as_dict()}))
    folder = root / spec.folder
    folder.mkdir()
    columns = [*EPISODE_COLUMNS, *(["beta_h"] if beta_h_ends else [])]
    with open(folder / "metrics.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, columns)
        writer.writeheader()
        for seed, final in enumerate(finals):
            for episode, t in enumerate((20.0, 40.0, 60.0 * minutes)):
                row = dict.fromkeys(columns, 0.0)
                row.update(
                    seed=seed,
                    episode=episode,
                    task_seconds=t,
                    discounted_return=final if t == 60.0 * minutes else 9.0,
                    decisions_per_second=2.0 if t == 60.0 * minutes else 50.0,
                    duration_mean=0.5 if t == 60.0 * minutes else 0.02,
                    wall_seconds=t / 2,  # the population runs at twice real time
                )
                if beta_h_ends:
                    row["beta_h"] = beta_h_ends[seed] if t == 60.0 * minutes else 0.005
                writer.writerow(row)
    return spec


def test_mean_and_95_percent_interval_of_known_numbers(tmp_path):
    fake_sweep(tmp_path, [1.0, 1.2, 0.8])
    (result,) = load_results(tmp_path)
    assert result.per_seed == [1.0, 1.2, 0.8]
    assert result.mean == pytest.approx(1.0)
    assert result.ci == pytest.approx(4.302653 * 0.2 / 3**0.5)  # sample std 0.2, t(0.975, 2)
    assert result.completed
    (table,) = sensitivity_tables([result])
    assert "| 0.005 | 3 | 1.00 +- 0.50 / 1.04 +- 0.08 (agree) |" in table


def test_the_sensitivity_grid_puts_each_cell_beside_the_thesis(tmp_path):
    fake_sweep(tmp_path, [1.0, 1.2, 0.8])
    results = load_results(tmp_path)
    cells = sensitivity_cells(results)["point_mass"]
    beta_hs, n_rbfs, ours, thesis = sensitivity_grid(cells, "point_mass", 50.0)
    assert beta_hs == [0.0, 0.005, 0.01] and n_rbfs == [1, 2, 3]
    np.testing.assert_allclose(ours[1, 2], [1.0, 4.302653 * 0.2 / 3**0.5], rtol=1e-6)
    assert np.isnan(ours[0, 0]).all() and np.count_nonzero(np.isfinite(ours[..., 0])) == 1
    np.testing.assert_allclose(thesis[1, 2], [1.04, 0.08])  # Table 5.1, beta_h 0.005, N_RBF 3
    np.testing.assert_allclose(thesis[0, 0], [1.08, 0.07])  # beta_h 0, N_RBF 1
    paths = plot_sensitivity_grid(results, tmp_path)
    assert [p.name for p in paths] == [
        "sensitivity_grid_point_mass.png",
        "sensitivity_grid_point_mass.pdf",
    ]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_a_cell_outside_the_thesis_interval_is_not_marked(tmp_path):
    fake_sweep(tmp_path, [0.1, 0.2, 0.15])
    (table,) = sensitivity_tables(load_results(tmp_path))
    assert "/ 1.04 +- 0.08 |" in table and "agree" not in table
    assert means_agree((1.0, 0.1), (1.1, 0.06)) and not means_agree((1.0, 0.1), (1.15, 0.06))


def test_a_seed_that_diverged_makes_the_cell_nan_and_says_so(tmp_path):
    fake_sweep(tmp_path, [1.0, float("nan"), 0.8, 0.9, 1.1])
    results = load_results(tmp_path)
    (table,) = sensitivity_tables(results)
    assert "| 0.005 | 3 | nan (1 seed not finite) / 1.04 +- 0.08 |" in table
    pytest.importorskip("rliable")
    (iqm,) = iqm_tables(results, reps=50)
    assert "nan (1 of 5 seeds not finite)" in iqm


def test_the_report_has_tables_and_figures(tmp_path):
    fake_sweep(tmp_path, [1.0, 1.2, 0.8])
    path = write_report(tmp_path)
    text = path.read_text()
    assert "Table 5.1" in text and "![final_vs_frequency](final_vs_frequency.png)" in text
    for name in ("final_vs_frequency", "learning_curves"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000
        assert (tmp_path / f"{name}.pdf").stat().st_size > 1000


def test_a_learned_beta_h_is_reported_but_left_out_of_the_thesis_tables(tmp_path):
    auto = (("beta_h", "auto"), ("target_decision_rate", 4.0), ("n_rbf", 3))
    fake_sweep(tmp_path, [0.3, 0.5, 0.4], settings=auto, beta_h_ends=[1e-6, 2e-6, 6e-6])
    results = load_results(tmp_path)
    assert sensitivity_cells(results) == {} and sensitivity_tables(results) == []
    text = write_report(tmp_path).read_text()  # the decision_cost sweep's report crashed here
    assert "| ctco beta_h=auto target_decision_rate=4.0 n_rbf=3 | 0.40 +- 0.25 |" in text
    # the rate it reached against its target (2 of 4 per second), and where beta_h ended
    row = "| ctco beta_h=auto target_decision_rate=4.0 n_rbf=3 | 50 Hz | 3 | 4 | 2.00 +- 0.00 "
    assert f"{row}| -50% | 3e-06; 1e-06 - 6e-06 |" in text
    assert (tmp_path / "learned_beta_h.png").stat().st_size > 1000


def test_a_fixed_beta_h_draws_no_beta_h_path(tmp_path):
    fake_sweep(tmp_path, [0.3, 0.5, 0.4])
    text = write_report(tmp_path).read_text()
    assert "learned beta_h" not in text and not (tmp_path / "learned_beta_h.png").exists()


def test_a_folder_without_a_sweep_is_refused(tmp_path):
    with pytest.raises(ValueError, match="not a sweep folder"):
        load_results(tmp_path)


def test_figure_4_2_is_drawn_without_training(tmp_path):
    from ctco.cli import main

    assert main(["sweep", "fig4_2", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig4_2_rbf_basis.png").stat().st_size > 1000


def test_the_interquartile_mean_and_its_bootstrap_interval_come_from_rliable(tmp_path):
    pytest.importorskip("rliable")
    # ten seeds scoring 0..9: the IQM is the mean of the middle half (2.5 of 10 cut at each
    # end, the two boundary values weighted by a half) = 4.5, and the interval must hold it
    fake_sweep(tmp_path, [float(v) for v in range(10)])
    (table,) = iqm_tables(load_results(tmp_path), reps=500)
    cell = table.splitlines()[-1].split("|")[2]
    iqm, low, high = (float(x) for x in re.findall(r"[-\d.]+", cell))
    assert iqm == 4.5 and 1.0 < low < 4.5 < high < 8.0


def test_no_interval_estimates_for_a_handful_of_seeds(tmp_path):
    fake_sweep(tmp_path, [1.0, 1.2, 0.8])
    assert iqm_tables(load_results(tmp_path)) == []


def test_figure_5_5_draws_the_commands_of_trained_agents_step_by_step(tmp_path):
    from ctco.agents import AGENTS
    from ctco.envs import make
    from ctco.experiments.plots import plot_trajectories
    from ctco.training.evaluate import record_episode

    spec = RunSpec(
        "ctco",
        "point_mass_obstacle",
        50.0,
        (0,),
        20 / 60,
        (("n_rbf", 2),),
        "ctco beta_h=0.005 N_RBF=2",
    )
    (tmp_path / "sweep.json").write_text(json.dumps({spec.folder: spec.as_dict()}))
    trained = AGENTS["ctco"](spec.task, hz=50, seed=0, hidden=(16, 16), batch_size=8, n_rbf=2)
    trained.learn(20.0, run_dir=tmp_path / spec.folder, eval_every=None, progress=False)
    figures = plot_trajectories(load_results(tmp_path), tmp_path, tmp_path)
    assert [p.name for p in figures] == ["fig5_5_trajectories.png", "fig5_5_trajectories.pdf"]
    assert figures[0].stat().st_size > 1000

    # the recording is the episode the executor would run: every decision's actions in order
    agent = AGENTS["ctco"].load(tmp_path / spec.folder / "model.npz")
    policy = agent.deterministic_policy(0)
    path = record_episode(make("point_mass_obstacle", hz=50, seed=0), policy, seed=7)
    assert path.actions.shape == (1000, 2) and path.observations.shape == (1001, 6)
    assert path.decision_starts[0] == 0 and (np.diff(path.decision_starts) >= 1).all()
    env = make("point_mass_obstacle", hz=50, seed=0)
    obs, _ = env.reset(seed=7)
    first = policy.decide(obs)
    np.testing.assert_array_equal(path.actions[: first.steps], first.actions)
    np.testing.assert_array_equal(path.observations[0], obs)


def test_the_cost_table_gives_wall_per_seed_task_minute_and_late_decision_rates(tmp_path):
    fake_sweep(tmp_path, [1.0, 1.2, 0.8], minutes=1.0)
    (table,) = cost_tables(load_results(tmp_path))
    # 30 s of wall for the 3-seed population's 1 minute: 10 s a seed-task-minute; the last
    # episode (the final 10%) decides twice a second
    assert "wall s per seed-task-minute" in table
    assert "| ctco beta_h=0.005 N_RBF=3 | 50 Hz | 3 | 1 | 10.0 | 2.00 | 0.500 |" in table


def test_the_iqm_interval_is_the_same_every_time_and_leaves_numpy_s_generator_alone():
    library = pytest.importorskip("rliable.library")
    metrics = pytest.importorskip("rliable.metrics")
    from ctco.experiments.tables import iqm_interval

    values = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    np.random.seed(123)  # noqa: NPY002  (rliable uses the global generator)
    expected_draw = np.random.random()  # noqa: NPY002
    np.random.seed(123)  # noqa: NPY002  (rliable uses the global generator)
    first = iqm_interval(values, 500, library, metrics)
    assert np.random.random() == expected_draw  # noqa: NPY002
    assert iqm_interval(values, 500, library, metrics) == first
    assert first[0] == pytest.approx(3.5)  # the mean of 2, 3, 4, 5


def test_a_run_whose_budget_cut_its_last_episode_counts_as_finished(tmp_path):
    # episodes end at 20, 40 and 50 s of a 60-second budget: the episode running at the
    # budget was never finished, so the episodes alone cannot say the run is done
    fake_sweep(tmp_path, [1.0, 2.0], minutes=50.0 / 60.0)
    spec = json.loads((tmp_path / "sweep.json").read_text())
    name = next(iter(spec))
    spec[name]["minutes"] = 1.0
    (tmp_path / "sweep.json").write_text(json.dumps(spec))
    (result,) = load_results(tmp_path)
    assert not result.completed and result.minutes == pytest.approx(50.0 / 60.0)
    (tmp_path / name / "summary.json").write_text("{not json")
    assert not load_results(tmp_path)[0].completed
    (tmp_path / name / "summary.json").write_text(
        json.dumps({"completed": True, "task_seconds": 30.0})  # a shorter budget's summary
    )
    assert not load_results(tmp_path)[0].completed
    (tmp_path / name / "summary.json").write_text(
        json.dumps({"completed": True, "task_seconds": 60.0})
    )
    (result,) = load_results(tmp_path)
    assert result.completed and result.minutes == 1.0
    assert result.per_seed == [1.0, 2.0]  # the episodes ending in the budget's last 10%


def test_the_report_goes_into_a_docs_page_block_with_its_figures_beside_it(tmp_path):
    from ctco.cli import main

    sweep = tmp_path / "table5_1"
    sweep.mkdir()
    fake_sweep(sweep, [1.0, 1.2, 0.8])
    docs = tmp_path / "docs"
    docs.mkdir()
    page = docs / "results.md"
    block = "<!-- report-table5_1:begin -->\nold\n<!-- report-table5_1:end -->"
    page.write_text(f"# Results\n\n{block}\nend\n")
    assert main(["report", str(sweep), "--write", str(page)]) == 0
    text = page.read_text()
    assert "old" not in text and text.endswith("<!-- report-table5_1:end -->\nend\n")
    assert "| 0.005 | 3 | 1.00 +- 0.50 / 1.04 +- 0.08 (agree) |" in text
    assert "# Report of" not in text  # the page has its own heading
    link = "![table5_1: final_vs_frequency](images/table5_1_final_vs_frequency.png)"
    assert link in text
    assert (docs / "images" / "table5_1_final_vs_frequency.png").stat().st_size > 1000
    assert (sweep / "report.md").exists()
    other = docs / "other.md"
    other.write_text("no block here\n")
    assert main(["report", str(sweep), "--write", str(other)]) == 2  # named, not a traceback


def test_an_archived_sweep_keeps_no_checkpoint_reports_the_same_and_counts_as_done(tmp_path):
    import shutil

    from ctco.cli import main
    from ctco.experiments.sweep import status_of

    root, dest = tmp_path / "table5_1", tmp_path / "kept" / "table5_1"
    root.mkdir()
    spec = fake_sweep(root, [0.5, 0.7, 0.9])
    folder = root / spec.folder
    (folder / "config.json").write_text(json.dumps({"seeds": [0, 1, 2], "task_seconds": 60.0}))
    (folder / "summary.json").write_text(json.dumps({"completed": True}))
    for heavy in ("checkpoint.npz", "model.npz"):
        (folder / heavy).write_bytes(b"\0" * 1000)
    assert main(["archive", str(root), str(dest)]) == 0
    assert sorted(p.name for p in (dest / spec.folder).iterdir()) == [
        "config.json",
        "metrics.csv",
        "summary.json",
    ]
    assert (
        (write_report(dest).read_text().split("![")[0])
        == (write_report(root).read_text().split("![")[0])
    )
    assert "0.70 +- 0.50" in (dest / "report.md").read_text()

    fresh = tmp_path / "next_machine"
    shutil.copytree(dest, fresh)  # a new checkout restores its finished runs
    assert status_of(spec, fresh).state == "done"
    for other in (
        RunSpec(**{**spec.__dict__, "seeds": (0, 1, 2, 3)}),
        RunSpec(**{**spec.__dict__, "minutes": 2.0}),
    ):
        status = status_of(other, fresh)
        assert status.state == "foreign" and "seeds [0, 1, 2] for 60 task-s" in status.error
    # never trained over, not even with --retry-failed: the copied run stays as it was
    from ctco.experiments.sweep import run_sweep

    before = (fresh / spec.folder / "metrics.csv").read_text()
    other = RunSpec(**{**spec.__dict__, "minutes": 2.0})
    (fresh / "sweep.json").unlink()
    result = run_sweep([other], fresh, retry_failed=True, say=lambda _: None)
    assert result.skipped_failed == [spec.folder] and not result.done and not result.failed
    assert (fresh / spec.folder / "metrics.csv").read_text() == before
    assert main(["archive", str(tmp_path / "nothing"), str(dest)]) == 2  # named, no traceback
    assert main(["archive", str(root), str(root)]) == 2


def test_the_final_window_is_the_last_tenth_of_the_budget_and_ends_with_it():
    from ctco.training.run_log import final_performance

    ends = np.arange(20.0, 401.0, 20.0)  # 20-second episodes of one seed, a 400-s run
    episodes = {"seed": np.zeros_like(ends), "task_seconds": ends, "discounted_return": ends}
    # at 200 s the last 10% is (180, 200]: the episode ending at 180 ran before it
    assert final_performance(episodes, [0], 200.0)["per_seed"]["0"] == 200.0
    # the 400-s run read at 400 s: 380 and 400; read at 300 s: nothing after 300 counts
    assert final_performance(episodes, [0], 400.0)["per_seed"]["0"] == 390.0
    assert final_performance(episodes, [0], 300.0)["per_seed"]["0"] == 290.0
    # a budget of a few episodes still counts the last episode it holds
    assert final_performance(episodes, [0], 50.0)["per_seed"]["0"] == 40.0


def test_the_authors_measure_averages_the_last_two_one_minute_bins():
    from ctco.training.run_log import final_performance, moving_average_performance

    ends = np.arange(20.0, 601.0, 20.0)  # 20-second episodes, a 10-minute run
    returns = ends.copy()
    returns[ends == 600.0] = 1000.0
    episodes = {"seed": np.zeros_like(ends), "task_seconds": ends, "discounted_return": returns}
    moving = moving_average_performance(episodes, [0], 600.0)
    # bins (540, 600] and (480, 540]: (560 + 580 + 1000) / 3 and (500 + 520 + 540) / 3
    assert moving["per_seed"]["0"] == pytest.approx(((2140 / 3) + 520) / 2)
    assert moving["window_seconds"] == 120.0
    # the last 10% is one bin here, (540, 600]: the two measures differ
    assert final_performance(episodes, [0], 600.0)["per_seed"]["0"] == pytest.approx(2140 / 3)
    # an empty bin is skipped: without the episodes of (480, 540] only the last bin counts
    gap = (ends <= 480) | (ends > 540)
    sparse = {k: v[gap] for k, v in episodes.items()}
    assert moving_average_performance(sparse, [0], 600.0)["per_seed"]["0"] == pytest.approx(
        2140 / 3
    )
    # two seeds: mean and Student's t interval across them
    both = {k: np.concatenate([v, v]) for k, v in episodes.items()}
    both["seed"] = np.repeat([0.0, 1.0], ends.size)
    both["discounted_return"] = np.concatenate([returns, returns + 10.0])
    two = moving_average_performance(both, [0, 1], 600.0)
    assert two["mean"] == pytest.approx(moving["per_seed"]["0"] + 5.0)
    assert two["ci95"] == pytest.approx(12.7062 * 10.0 / np.sqrt(2) / np.sqrt(2), rel=1e-4)


def fake_comparison(root, returns_by_hz):
    """SAC on cheetah at each rate of ``returns_by_hz``: per seed, 20-second episodes for two
    minutes, all returning that seed's value."""
    runs = {}
    for hz, finals in returns_by_hz.items():
        spec = RunSpec("sac", "cheetah", hz, tuple(range(len(finals))), 2.0, (), "sac")
        runs[spec.folder] = spec.as_dict()
        folder = root / spec.folder
        folder.mkdir()
        with open(folder / "metrics.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, EPISODE_COLUMNS)
            writer.writeheader()
            for seed, final in enumerate(finals):
                for episode, t in enumerate(np.arange(20.0, 121.0, 20.0)):
                    row = dict.fromkeys(EPISODE_COLUMNS, 1.0)
                    late = final if t > 60.0 else final - 1.0  # the first minute returns less
                    row.update(seed=seed, episode=episode, task_seconds=t, discounted_return=late)
                    writer.writerow(row)
    (root / "sweep.json").write_text(json.dumps(runs))


def test_the_comparison_gives_both_measures_and_the_paired_difference(tmp_path):
    from ctco.experiments.tables import comparison_tables, paired_tables

    fake_comparison(tmp_path, {50.0: [1.0, 2.0, 3.0], 500.0: [1.5, 2.1, 3.6]})
    results = load_results(tmp_path)
    ours, authors = comparison_tables(results)
    assert "| sac | 2.00 +- 2.48 | 2.40 +- 2.69 | 3 |" in ours
    # the last two one-minute bins: (60, 120] holds the late episodes, (0, 60] the early ones
    assert "moving average of the last 2 one-minute bins" in authors
    assert "| sac | 1.50 +- 2.48 | 1.90 +- 2.69 |" in authors
    (paired,) = paired_tables(results)
    # differences 0.5, 0.1, 0.6: mean 0.4, sd 0.265, t(0.975, 2) = 4.303
    half = 4.302653 * np.std([0.5, 0.1, 0.6], ddof=1) / np.sqrt(3)
    assert f"| sac | 500 - 50 Hz | +0.40 +- {half:.2f} | 0.12 | 3 |" in paired


def test_metrics_of_none_of_the_runs_seeds_are_named(tmp_path):
    spec = fake_sweep(tmp_path, [0.5, 0.7])
    sweep = json.loads((tmp_path / "sweep.json").read_text())
    sweep[spec.folder]["seeds"] = [7, 8]
    (tmp_path / "sweep.json").write_text(json.dumps(sweep))
    with pytest.raises(ValueError, match=r"seeds \[0, 1\], none of the run's seeds \[7, 8\]"):
        load_results(tmp_path)


def test_a_configuration_trained_in_parts_is_reported_as_one(tmp_path):
    """`ctco sweep --seeds-per-run`: the parts' seeds together give the same cell as one
    population of the same seeds, finished only when every part is."""
    from dataclasses import replace

    from ctco.experiments.specs import split_seeds
    from ctco.experiments.sweep import check_same_sweep, plan_runs

    whole = tmp_path / "whole"
    whole.mkdir()
    spec = fake_sweep(whole, [1.0, 1.2, 0.8])
    (cell,) = load_results(whole)

    parted = tmp_path / "parted"
    parts = split_seeds(spec, 2)
    assert [p.folder for p in parts] == [spec.folder + "_seeds0-1", spec.folder + "_seed2"]
    assert "part" not in spec.as_dict()  # a whole run's record is as before parts existed
    (parted / parts[0].folder).mkdir(parents=True)
    (parted / parts[1].folder).mkdir()
    (parted / "sweep.json").write_text(json.dumps({p.folder: p.as_dict() for p in parts}))
    lines = (whole / spec.folder / "metrics.csv").read_text().splitlines()
    for part in parts:
        rows = [r for r in lines[1:] if int(float(r.split(",")[0])) in part.seeds]
        (parted / part.folder / "metrics.csv").write_text("\n".join([lines[0], *rows]) + "\n")
    (joined,) = load_results(parted)
    assert joined.spec.seeds == (0, 1, 2) and joined.per_seed == cell.per_seed
    assert (joined.mean, joined.ci, joined.completed) == (cell.mean, cell.ci, True)
    assert joined.wall_seconds == pytest.approx(2 * cell.wall_seconds)  # two parts, one core
    # each part took the population's 30 s: 60 s for three seed-task-minutes
    assert "| 50 Hz | 3 | 1 | 20.0 |" in cost_tables([joined])[0]
    assert sensitivity_tables([joined]) == sensitivity_tables([cell])
    rows = seed_rows([joined], parted)
    assert [r["folder"] for r in rows] == [parts[0].folder] * 2 + [parts[1].folder]
    assert [r["final_performance"] for r in rows] == cell.per_seed

    (parted / parts[1].folder / "metrics.csv").unlink()  # a part not started yet
    (short,) = load_results(parted)
    assert short.per_seed == [1.0, 1.2] and not short.completed
    table = sensitivity_tables([short])[0]
    assert "| 1.10 +- 1.27 (2 of 3 seeds) /" in table
    assert "(ours: 3 seeds (1 cell with seeds to come), 1 task-minute;" in table.splitlines()[0]

    # the sweep keeps the folder's split: the parts it holds, the seeds they miss as parts
    more = replace(spec, seeds=(0, 1, 2, 3))
    planned = plan_runs([more], parted)
    assert [p.folder for p in planned] == [p.folder for p in parts] + [spec.folder + "_seed3"]
    assert [p.folder for p in plan_runs([spec], whole, seeds_per_run=1)] == [spec.folder]
    fresh = [p.folder for p in plan_runs([spec], tmp_path / "new", seeds_per_run=2)]
    assert fresh == [p.folder for p in parts]
    listed = tmp_path / "listed"  # a sweep that listed the run whole but never started it
    listed.mkdir()
    (listed / "sweep.json").write_text(json.dumps({spec.folder: spec.as_dict()}))
    assert plan_runs([spec], listed, seeds_per_run=2) == parts
    check_same_sweep(listed, parts)
    assert sorted(json.loads((listed / "sweep.json").read_text())) == sorted(
        p.folder for p in parts
    )

    twice = {p.folder: p.as_dict() for p in parts}
    twice[spec.folder] = spec.as_dict()
    (parted / "sweep.json").write_text(json.dumps(twice))
    (parted / spec.folder).mkdir()
    (parted / spec.folder / "metrics.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match="train some seeds twice"):
        load_results(parted)


def test_the_seed_table_gives_each_seeds_numbers_behind_the_cell(tmp_path):
    spec = fake_sweep(tmp_path, [1.0, 1.2, 0.8], minutes=1.0)
    with open(tmp_path / spec.folder / "eval.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["seed", "task_seconds", "discounted_return_mean"])
        for seed in (0, 1):  # seed 2 never evaluated; an evaluation after the budget is not read
            writer.writerows([[seed, 30.0, 0.1 + seed], [seed, 60.0, 0.5 + seed], [seed, 90.0, 7]])
    write_report(tmp_path)
    with open(tmp_path / "seeds.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["final_performance"]) for r in rows] == [1.0, 1.2, 0.8]
    # bins (0, 60]: the episodes at 20 and 40 s (9.0) and the last one
    expected = [(9.0 + 9.0 + v) / 3 for v in (1.0, 1.2, 0.8)]
    moving = [float(r["final_performance_moving_average"]) for r in rows]
    np.testing.assert_allclose(moving, expected, rtol=1e-4)  # seeds.csv keeps 5 digits
    assert [r["evaluation"] for r in rows] == ["0.5", "1.5", "nan"]
    assert [r["evaluation_task_minutes"] for r in rows] == ["1.0", "1.0", "nan"]
    assert {r["best_training_episode"] for r in rows} == {"9.0"}  # the early episodes' 9.0
    assert {(r["decisions_per_second"], r["duration_mean"]) for r in rows} == {("2.0", "0.5")}
    assert {r["folder"] for r in rows} == {spec.folder}
    assert "seeds.csv" in (tmp_path / "report.md").read_text()


def test_the_frequency_axis_is_labelled_at_the_measured_rates_only():
    from ctco.experiments.plots import _frequency_axis, _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots()
    ax.plot([50.0, 500.0], [0.0, 1.0])
    _frequency_axis(ax, [50.0, 100.0, 250.0, 500.0])
    fig.canvas.draw()
    assert [t.get_text() for t in ax.get_xticklabels()] == ["50", "100", "250", "500"]
    assert list(ax.get_xticks()) == [50.0, 100.0, 250.0, 500.0]
    assert ax.get_xticklabels(minor=True) == []
    assert ax.get_xscale() == "log"
    plt.close(fig)


def test_the_cost_table_lists_each_configuration_from_the_lowest_rate_up():
    import pathlib
    import re

    archive = pathlib.Path(__file__).resolve().parent.parent / "results" / "sweeps" / "fig5_3"
    (table,) = [t for t in cost_tables(load_results(archive)) if t.startswith("### cheetah")]
    rows = [re.match(r"\| (.+?) \| (\d+) Hz", line) for line in table.splitlines()[4:]]
    cells = [(m.group(1), float(m.group(2))) for m in rows if m]
    labels = list(dict.fromkeys(label for label, _ in cells))
    assert len(cells) >= 4 and cells == sorted(cells, key=lambda c: (labels.index(c[0]), c[1]))
    assert [label for label, _ in cells] == sorted(
        (label for label, _ in cells), key=labels.index
    )  # each configuration's rows together


def test_the_tasks_own_measures_are_reported_per_seed_and_per_cell(tmp_path):
    from ctco.experiments.tables import measure_tables

    spec = fake_sweep(tmp_path, [1.0, 1.2, 0.8], minutes=1.0)
    folder = tmp_path / spec.folder
    with open(folder / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    shares = {0: 0.2, 1: 0.4, 2: 0.9}
    for row in rows:  # the final episode has the seed's share, the early ones 0.99
        late = float(row["task_seconds"]) == 60.0
        row["rejected_share"] = shares[int(float(row["seed"]))] if late else 0.99
        row["goal_share"] = "nan" if row["seed"] == "2" or not late else 0.5
        row["interruptions_per_second"] = 3.0 if late else 30.0  # CTCO's interruption column
    with open(folder / "metrics.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (folder / "config.json").write_text(json.dumps({"task_measures": ["rejected_share"]}))
    # the config names the measures: a column it does not name is no measure
    (result,) = load_results(tmp_path)
    assert result.measures == ("rejected_share",)
    (folder / "config.json").write_text(
        json.dumps({"task_measures": ["rejected_share", "goal_share", "not_logged"]})
    )
    (result,) = load_results(tmp_path)
    assert result.measures == ("rejected_share", "goal_share")
    (table,) = measure_tables([result])
    # goal_share: seeds 0 and 1 (seed 2 has none), 0.5 each
    half = 4.302653 * np.std([0.2, 0.4, 0.9], ddof=1) / np.sqrt(3)
    head = "| configuration | F | seeds | rejected_share | goal_share | interruptions_per_second |"
    assert head in table
    cells = f"0.50 +- {half:.2f} | 0.50 +- 0.00 (2 seeds) | 3.00 +- 0.00"
    row = f"| ctco beta_h=0.005 N_RBF=3 | 50 Hz | 3 | {cells} |"
    assert row in table
    write_report(tmp_path)
    with open(tmp_path / "seeds.csv", newline="") as f:
        seeds = list(csv.DictReader(f))
    assert [float(r["rejected_share"]) for r in seeds] == [0.2, 0.4, 0.9]
    assert [r["goal_share"] for r in seeds] == ["0.5", "0.5", "nan"]
    assert [r["interruptions_per_second"] for r in seeds] == ["3.0"] * 3
    assert "the episodes' own measures, final 10%" in (tmp_path / "report.md").read_text()
    (folder / "config.json").unlink()  # a run older than the measures: none reported
    (result,) = load_results(tmp_path)
    assert result.measures == ()
    assert "| interruptions_per_second |" in measure_tables([result])[0]


def test_a_measure_without_values_in_any_run_gets_no_column_and_a_task_without_any_no_table(
    tmp_path,
):
    """point_mass_moving's static variant logs return_after_jump, but its target never jumps:
    every value is NaN, so the column (and there the whole table) would be empty."""
    from ctco.experiments.tables import measure_tables

    spec = fake_sweep(tmp_path, [1.0, 1.2, 0.8], minutes=1.0)
    folder = tmp_path / spec.folder
    with open(folder / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        row["return_after_jump"] = "nan"
        row["rejected_share"] = 0.5
    with open(folder / "metrics.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    measures = ["return_after_jump", "rejected_share"]
    (folder / "config.json").write_text(json.dumps({"task_measures": measures}))
    (result,) = load_results(tmp_path)
    assert result.measures == ("return_after_jump", "rejected_share")
    (table,) = measure_tables([result])
    assert "| configuration | F | seeds | rejected_share |" in table
    assert "return_after_jump" not in table
    (folder / "config.json").write_text(json.dumps({"task_measures": ["return_after_jump"]}))
    (result,) = load_results(tmp_path)
    assert measure_tables([result]) == []


def test_welch_difference_is_scipys_welch_test_and_its_interval():
    from scipy import stats

    from ctco.core.statistics import welch_difference

    a, b = [0.21, 0.18, 0.25, 0.19, 0.22], [0.58, 0.41, 0.66, 0.70]
    diff, half, p = welch_difference(a, b)
    expected = stats.ttest_ind(a, b, equal_var=False)
    assert diff == pytest.approx(np.mean(a) - np.mean(b), abs=1e-15)
    assert p == pytest.approx(expected.pvalue, rel=1e-10)
    low, high = expected.confidence_interval(0.95)
    assert (diff - half, diff + half) == pytest.approx((low, high), rel=1e-10)
    assert np.isnan(welch_difference([1.0], b)[2])  # one seed: no test
    assert welch_difference([1.0, 1.0], [2.0, 2.0]) == (-1.0, 0.0, 0.0)


def test_agents_are_compared_rate_by_rate_against_the_first_configuration(tmp_path):
    from ctco.experiments.tables import agent_difference_tables

    runs = {}
    finals = {("ctco", 50.0): [1.0, 1.2, 0.8], ("sac", 50.0): [2.0, 2.5, 1.9, 2.2]}
    finals[("ctco", 500.0)], finals[("sac", 500.0)] = [1.1, 0.9], [0.1, 0.0, 0.2]
    for (agent, hz), values in finals.items():
        spec = RunSpec(agent, "cheetah", hz, tuple(range(len(values))), 2.0, (), agent)
        runs[spec.folder] = spec.as_dict()
        (tmp_path / spec.folder).mkdir()
        with open(tmp_path / spec.folder / "metrics.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, EPISODE_COLUMNS)
            writer.writeheader()
            for seed, final in enumerate(values):
                row = dict.fromkeys(EPISODE_COLUMNS, 1.0)
                row.update(seed=seed, episode=0, task_seconds=120.0, discounted_return=final)
                writer.writerow(row)
    (tmp_path / "sweep.json").write_text(json.dumps(runs))
    (table,) = agent_difference_tables(load_results(tmp_path))
    from scipy import stats

    p50 = stats.ttest_ind([1.0, 1.2, 0.8], [2.0, 2.5, 1.9, 2.2], equal_var=False).pvalue
    assert "### cheetah: ctco minus each other configuration, rate by rate" in table
    assert re.search(rf"\| sac \| 50 Hz \| -1\.15 \+- [0-9.]+ \| {p50:.1g} \| 3 / 4 \|", table)
    assert re.search(r"\| sac \| 500 Hz \| \+0\.90 \+- [0-9.]+ \| [0-9.]+ \| 2 / 3 \|", table)
    only_one_agent = [r for r in load_results(tmp_path) if r.spec.agent == "sac"]
    assert agent_difference_tables(only_one_agent) == []


def test_parts_with_different_columns_join_with_nan_where_a_part_lacks_one(tmp_path):
    """A part written by a newer version logs a measure an older part's file lacks: the report
    joins them in either order, the older part's seeds without the measure."""
    from ctco.experiments.specs import split_seeds

    whole = tmp_path / "whole"
    whole.mkdir()
    spec = fake_sweep(whole, [1.0, 1.2, 0.8])
    lines = (whole / spec.folder / "metrics.csv").read_text().splitlines()
    parts = split_seeds(spec, 2)
    parted = tmp_path / "parted"
    for part, newer in zip(parts, (False, True), strict=True):
        (parted / part.folder).mkdir(parents=True)
        rows = [r for r in lines[1:] if int(float(r.split(",")[0])) in part.seeds]
        if newer:
            rows = [r + ",0.3" for r in rows]
            (parted / part.folder / "config.json").write_text('{"task_measures": ["goal_share"]}')
        head = lines[0] + (",goal_share" if newer else "")
        (parted / part.folder / "metrics.csv").write_text("\n".join([head, *rows]) + "\n")
    for order in (parts, parts[::-1]):
        (parted / "sweep.json").write_text(json.dumps({p.folder: p.as_dict() for p in order}))
        (joined,) = load_results(parted)
        assert joined.per_seed == [1.0, 1.2, 0.8] and joined.measures == ("goal_share",)
        shares = {r["seed"]: r["goal_share"] for r in seed_rows([joined], parted)}
        assert np.isnan(shares[0]) and np.isnan(shares[1]) and shares[2] == 0.3


def test_a_learned_beta_h_is_set_beside_the_fixed_ones_of_other_sweeps(tmp_path):
    from scipy import stats

    from ctco.cli import main

    auto = (("beta_h", "auto"), ("target_decision_rate", 4.0), ("n_rbf", 3))
    folders = {
        "learned": (auto, [0.3, 0.5, 0.4]),
        "fixed_a": ((("beta_h", 0.005), ("n_rbf", 3)), [1.0, 1.2, 0.8]),
        "fixed_b": ((("beta_h", 0.0), ("n_rbf", 3)), [0.2, 0.3, 0.1]),
        "other_n_rbf": ((("beta_h", 0.005), ("n_rbf", 1)), [5.0, 5.0, 5.0]),
    }
    for name, (settings, finals) in folders.items():
        (tmp_path / name).mkdir()
        fake_sweep(tmp_path / name, finals, settings=settings, beta_h_ends=[1e-3] * 3)
    against = [str(tmp_path / name) for name in ("fixed_a", "fixed_b", "other_n_rbf")]
    assert main(["report", str(tmp_path / "learned"), "--against", *against]) == 0
    text = (tmp_path / "learned" / "report.md").read_text()
    assert "### point_mass: the learned beta_h against fixed ones" in text
    learned = "| ctco beta_h=auto target_decision_rate=4.0 n_rbf=3 | this sweep | 50 Hz | 3 "
    assert f"{learned}| 0.40 +- 0.25 | 2.00 |  |  |" in text
    # sorted by beta_h; the learned one minus each, Welch's test as scipy's
    p_a = stats.ttest_ind([0.3, 0.5, 0.4], [1.0, 1.2, 0.8], equal_var=False).pvalue
    p_b = stats.ttest_ind([0.3, 0.5, 0.4], [0.2, 0.3, 0.1], equal_var=False).pvalue
    best = "| ctco beta_h=0.005 n_rbf=3 (best) | fixed_a | 50 Hz | 3 | 1.00 +- 0.50 | 2.00 "
    worst = "| ctco beta_h=0.0 n_rbf=3 (worst) | fixed_b | 50 Hz | 3 | 0.20 +- 0.25 | 2.00 "
    best, worst = best + "| -0.60 +- ", worst + "| +0.20 +- "
    assert text.index(worst) < text.index(best)
    assert re.search(re.escape(best) + rf"[0-9.]+ \| {p_a:.1g} \|", text)
    assert re.search(re.escape(worst) + rf"[0-9.]+ \| {p_b:.2f} \|", text)
    assert "other_n_rbf" not in text  # N_RBF 1 is not a peer of N_RBF 3
    assert main(["report", str(tmp_path / "learned")]) == 0  # without --against: no such table
    assert "against fixed ones" not in (tmp_path / "learned" / "report.md").read_text()


def test_a_half_finished_learned_run_is_set_beside_the_fixed_ones_where_it_is(tmp_path):
    from ctco.experiments.tables import learned_against_fixed_tables

    auto = (("beta_h", "auto"), ("target_decision_rate", 4.0), ("n_rbf", 3))
    for name in ("learned", "fixed"):
        (tmp_path / name).mkdir()
    fake_sweep(tmp_path / "fixed", [1.0, 1.2, 0.8], minutes=2.0)
    fake_sweep(tmp_path / "learned", [0.3, 0.5], settings=auto, beta_h_ends=[1e-3] * 2)
    sweep = json.loads((tmp_path / "learned" / "sweep.json").read_text())
    for spec in sweep.values():
        spec["minutes"] = 2.0  # its episodes reach 1 of its 2 task-minutes
    (tmp_path / "learned" / "sweep.json").write_text(json.dumps(sweep))
    fixed = [("fixed", r) for r in load_results(tmp_path / "fixed")]
    (table,) = learned_against_fixed_tables(load_results(tmp_path / "learned"), fixed)
    assert "target_decision_rate=4.0 n_rbf=3 (at 1 of 2 task-min) | this sweep |" in table
    # the fixed run is read where the learned one is: its last episode by minute 1 returned 9
    assert "| ctco beta_h=0.005 N_RBF=3 (at 1 of 2 task-min) | fixed | 50 Hz | 3 | 9.00" in table


def test_peers_of_a_learned_beta_h_fill_in_defaults_and_rank_finite_means_only(tmp_path):
    from ctco.experiments.tables import _best_and_worst, learned_against_fixed_tables

    auto = (("beta_h", "auto"), ("target_decision_rate", 4.0), ("beta_h_init", 0.01))
    specs = {
        "learned": (auto, [0.3, 0.5]),
        "default_beta_h": ((("n_rbf", 3), ("d_max", 1.0)), [0.2, 0.4]),  # beta_h's default
        "other_d_max": ((("beta_h", 0.01), ("d_max", 2.0)), [0.2, 0.4]),
    }
    for name, (settings, finals) in specs.items():
        (tmp_path / name).mkdir()
        fake_sweep(tmp_path / name, finals, settings=settings, beta_h_ends=[1e-3] * 2)
    fixed = [(n, r) for n in ("default_beta_h", "other_d_max") for r in load_results(tmp_path / n)]
    (table,) = learned_against_fixed_tables(load_results(tmp_path / "learned"), fixed)
    assert "| ctco n_rbf=3 d_max=1.0 | default_beta_h | 50 Hz | 2 | 0.30 +- 1.27 |" in table
    assert "other_d_max" not in table  # d_max differs from the learned run's default
    nan = float("nan")
    assert _best_and_worst([nan, 0.2, 0.5], [5] * 3) == ["", " (worst)", " (best)"]
    assert _best_and_worst([0.2, 0.2], [5, 5]) == ["", ""] and _best_and_worst([0.3], [5]) == [""]
    # a one-seed mean is not ranked: the highest here has one seed
    assert _best_and_worst([0.9, 0.2, 0.5], [1, 5, 5]) == ["", " (worst)", " (best)"]
    assert _best_and_worst([0.9, 0.2], [1, 5]) == ["", ""]


def test_every_configuration_is_in_the_legend_in_one_colour_across_panels(tmp_path, monkeypatch):
    """Panels of task variants show different configurations (moving_bag: the still-bag run has
    a panel of its own): the one legend names all of them, and a configuration keeps its colour
    from panel to panel (matplotlib's cycle would restart in each)."""
    import dataclasses

    from ctco.experiments import plots

    fake_sweep(tmp_path, [1.0, 1.2, 0.8])
    (plain,) = load_results(tmp_path)
    still = dataclasses.replace(
        plain,
        spec=dataclasses.replace(
            plain.spec, label="ctco on the still bag", task_options=(("bag_speed", 0.0),)
        ),
    )
    assert still.spec.task_name != plain.spec.task_name  # a panel of its own in both figures
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, stem, tight=True: figures.append(fig) or [])
    plots.plot_learning_curves([plain, still], tmp_path)
    plots.plot_final_vs_frequency([plain, still], tmp_path)
    for fig in figures:
        assert len(fig.axes) == 2
        legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        assert len(legends) == 1
        assert sorted(t.get_text() for t in legends[0].get_texts()) == [
            "ctco beta_h=0.005 N_RBF=3",
            "ctco on the still bag",
        ]
        colours = {  # each panel's own lines (an errorbar's handle holds its data line)
            label: (handle.lines[0] if hasattr(handle, "lines") else handle).get_color()
            for ax in fig.axes
            for handle, label in zip(*ax.get_legend_handles_labels(), strict=True)
        }
        assert colours == {"ctco beta_h=0.005 N_RBF=3": "C0", "ctco on the still bag": "C1"}


def test_past_ten_configurations_the_colours_repeat_with_another_line_style():
    from ctco.experiments import plots

    class Named:
        def __init__(self, name):
            self.name = name

    styles = plots._styles([Named(f"c{i}") for i in range(12)])
    assert styles["c0"] == {"color": "C0", "linestyle": "-"}
    assert styles["c10"] == {"color": "C0", "linestyle": "--"}
    assert len({tuple(s.values()) for s in styles.values()}) == 12
