"""The thesis' experiments as named specs: each is a list of runs, each run one `ctco train`.

A run is one agent configuration on one task at one frequency, with all its seeds trained as
one population (``vmap`` over seeds is faster on one core than seeds one after another), or
some of them as one part of the configuration (`split_seeds`, ``--seeds-per-run``). Every
experiment takes overrides for a reduced version: fewer seeds, fewer task-minutes, a subset of
the frequencies or of the tasks. ``ctco sweep NAME --dry-run`` lists its runs.

| name | what (thesis) |
|---|---|
| table5_1, table5_2, table5_3 | CTCO on point_mass / cheetah / ball_in_cup: beta_h x N_RBF x F |
| fig5_3 | CTCO (N_RBF 3; beta_h 0.005 and the caption's 0.05), SAC, FiGAR-SAC, DAC-PPO |
| fig5_4 | point_mass_obstacle at 50 Hz: CTCO beta_h x N_RBF, SAC, FiGAR-SAC |
| fig5_5 | the runs of fig5_4 whose trajectories the figure shows (FiGAR, CTCO N_RBF 2, 3) |
| fig4_2 | no runs: the RBF basis and sampled options, drawn by ``ctco report`` |
| fig5_6 | visual_reacher at 25, 50, 100 Hz: CTCO (beta_h 0.02, N_RBF 2) and SAC, 5 seeds, 100 min |
| halfcheetah | not in the thesis: CTCO and SAC on gymnasium's HalfCheetah-v5 at 50 and 500 Hz |
| decision_cost | not in the thesis: CTCO with a learned beta_h towards 4 decisions per second |
| moving_target | not in the thesis (its 6.1): CTCO without and with interruption, SAC, and |
| | CTCO trained on the static target, on point_mass_moving at 50 and 500 Hz |
| moving_bag | the same on visual_reacher_moving at 25 Hz: Figure 5.6's reduced CTCO, one seed |
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

THESIS_FREQUENCIES = (50.0, 100.0, 250.0, 500.0)
THESIS_SEEDS = 30
THESIS_MINUTES = 400.0
AGENT_NAMES = ("ctco", "dac", "figar", "sac")
"""The agents a run can name: the keys of ``ctco.agents.AGENTS``, here without importing JAX."""


@dataclass(frozen=True)
class RunSpec:
    """One `ctco train`: an agent configuration, a task, a frequency, seeds and a budget."""

    agent: str
    task: str
    hz: float
    seeds: tuple[int, ...]
    minutes: float
    settings: tuple[tuple[str, Any], ...] = ()
    label: str = ""
    """How the report names the configuration (e.g. ``ctco beta_h=0.005 N_RBF=3``)."""
    part: bool = False
    """Some of a configuration's seeds, trained as a run of their own (`split_seeds`); the
    report joins the parts of one configuration."""
    task_options: tuple[tuple[str, Any], ...] = ()
    """The task's own options (``ctco train --option``, e.g. ``jump_every=inf``)."""

    @property
    def configuration(self) -> str:
        """The configuration's name: agent, task and its options, frequency and settings."""
        parts = [self.agent, self.task]
        parts += [f"{key}{setting_text(value)}" for key, value in self.task_options]
        parts += [f"{self.hz:g}hz"]
        parts += [f"{key}{setting_text(value)}" for key, value in self.settings]
        return "_".join(parts)

    @property
    def task_name(self) -> str:
        """The task as the report names it: ``point_mass_moving``, or with its options
        ``point_mass_moving (jump_every=inf)`` (a task with other options is another task)."""
        if not self.task_options:
            return self.task
        options = ", ".join(f"{k}={setting_text(v)}" for k, v in self.task_options)
        return f"{self.task} ({options})"

    @property
    def folder(self) -> str:
        """The run's folder name inside the sweep's folder: the configuration's name, and for a
        part its seeds (``..._seeds0-1``, ``..._seed4``)."""
        if not self.part:
            return self.configuration
        return f"{self.configuration}_{seeds_text(self.seeds)}"

    def with_settings(self, given: dict[str, Any]) -> RunSpec:
        """This run with ``given`` settings (typed values): one it has already is replaced in
        place, a new one joins the end of its folder's name and its label."""
        settings = {**dict(self.settings), **given}
        names_itself = self.agent == "ctco" and {"beta_h", "n_rbf"} <= settings.keys()
        label = self.label
        if names_itself:  # the label's beta_h and N_RBF follow; what follows them stays
            before, rest = dict(self.settings), ""
            if {"beta_h", "n_rbf"} <= before.keys():
                prefix = ctco_label(before["beta_h"], before["n_rbf"])
                rest = label[len(prefix) :] if label.startswith(prefix) else ""
            label = ctco_label(settings["beta_h"], settings["n_rbf"]) + rest
        others = [
            f"{key}={setting_text(value)}"
            for key, value in given.items()
            if not (names_itself and key in ("beta_h", "n_rbf"))
        ]
        return replace(self, settings=tuple(settings.items()), label=" ".join([label, *others]))

    def setting_strings(self) -> list[str]:
        """The settings as ``ctco train --set`` takes them."""
        return [f"{key}={setting_text(value)}" for key, value in self.settings]

    def as_dict(self) -> dict[str, Any]:
        return {
            "agent": self.agent,
            "task": self.task,
            "hz": self.hz,
            "seeds": list(self.seeds),
            "minutes": self.minutes,
            "settings": _listed(self.settings),
            "label": self.label,
            **({"part": True} if self.part else {}),
            **({"task_options": _listed(self.task_options)} if self.task_options else {}),
        }

    @staticmethod
    def from_dict(d: dict[str, Any]) -> RunSpec:
        return RunSpec(
            d["agent"],
            d["task"],
            float(d["hz"]),
            tuple(int(s) for s in d["seeds"]),
            float(d["minutes"]),
            _tupled(d["settings"]),
            d.get("label", ""),
            bool(d.get("part", False)),
            _tupled(d.get("task_options", {})),
        )


def _listed(pairs: tuple[tuple[str, Any], ...]) -> dict[str, Any]:
    """Settings or task options as JSON holds them (tuples as lists)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in pairs}


def _tupled(values: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    """`_listed` read back."""
    return tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in values.items())


def seeds_text(seeds: Sequence[int]) -> str:
    """``(4,) -> "seed4"``, ``(0, 1, 2) -> "seeds0-2"``, ``(0, 2) -> "seeds0+2"``."""
    if len(seeds) == 1:
        return f"seed{seeds[0]}"
    if list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"seeds{seeds[0]}-{seeds[-1]}"
    return "seeds" + "+".join(str(s) for s in seeds)


def split_seeds(run: RunSpec, per_run: int) -> list[RunSpec]:
    """The run as runs of at most ``per_run`` of its seeds each (parts of one configuration).
    On this project's CPU five one-seed parts of CTCO cost about what one population of five
    does (docs/results.md, the table5_1 section), and each ends sooner: a sweep stopped at the
    end of a working session loses less."""
    if per_run < 1:
        raise ValueError(f"seeds per run must be >= 1, got {per_run}")
    if len(run.seeds) <= per_run:
        return [run]
    chunks = [run.seeds[i : i + per_run] for i in range(0, len(run.seeds), per_run)]
    return [replace(run, seeds=chunk, part=True) for chunk in chunks]


def setting_text(value: Any) -> str:
    """``0.005 -> "0.005"``, ``(64, 64) -> "64x64"``: how a setting reads in names and --set."""
    if isinstance(value, tuple | list):
        return "x".join(setting_text(v) for v in value)
    return f"{value:g}" if isinstance(value, int | float) else str(value)


Grid = Callable[[Sequence[float], tuple[int, ...], float], list[RunSpec]]


@dataclass(frozen=True)
class Experiment:
    """A named experiment: its runs for given frequencies, seeds and budget."""

    name: str
    title: str
    grid: Grid
    frequencies: tuple[float, ...] = THESIS_FREQUENCIES
    seeds: int = THESIS_SEEDS
    minutes: float = THESIS_MINUTES
    notes: str = ""
    folder: str = ""
    """The sweep folder's name under runs/sweeps/ when it is not the experiment's own (fig5_5
    shares fig5_4's runs)."""

    @property
    def default_folder(self) -> str:
        return f"runs/sweeps/{self.folder or self.name}"

    def runs(
        self,
        seeds: Sequence[int] | None = None,
        minutes: float | None = None,
        hz: Sequence[float] | None = None,
        tasks: Sequence[str] | None = None,
        agents: Sequence[str] | None = None,
        labels: Sequence[str] | None = None,
    ) -> list[RunSpec]:
        """The runs, at the thesis' scale unless reduced by the overrides; ``tasks``,
        ``agents`` and ``labels`` (configurations, as ``ctco_label`` names them) pick a subset."""
        chosen_hz = tuple(dict.fromkeys(float(f) for f in (self.frequencies if hz is None else hz)))
        unknown = sorted(set(chosen_hz) - set(self.frequencies))
        if unknown:
            allowed = ", ".join(f"{f:g}" for f in self.frequencies)
            raise ValueError(
                f"experiment {self.name!r} runs at {allowed} Hz, not at {unknown[0]:g} Hz"
            )
        seed_list = tuple(range(self.seeds)) if seeds is None else tuple(seeds)
        if not seed_list:
            raise ValueError("an experiment needs at least one seed")
        budget = self.minutes if minutes is None else float(minutes)
        if budget <= 0:
            raise ValueError(f"minutes must be > 0, got {budget}")
        runs = self.grid(chosen_hz, seed_list, budget)
        runs = self._subset(runs, "task", tasks)
        runs = self._subset(runs, "agent", agents)
        return self._subset(runs, "label", labels)

    def _subset(
        self, runs: list[RunSpec], field_name: str, wanted: Sequence[str] | None
    ) -> list[RunSpec]:
        """The runs whose ``field_name`` (task, agent or label) is one of ``wanted`` (None:
        all)."""
        if wanted is None:
            return runs
        known = sorted({getattr(r, field_name) for r in runs})
        unknown = sorted(set(wanted) - set(known))
        if unknown:
            names = [repr(k) for k in known] if field_name == "label" else known
            raise ValueError(
                f"experiment {self.name!r} has no {field_name} {unknown[0]!r}; "
                f"its {field_name}s: {', '.join(names)}"
            )
        return [r for r in runs if getattr(r, field_name) in wanted]


def ctco_label(beta_h: float | str, n_rbf: int) -> str:
    return f"ctco beta_h={setting_text(beta_h)} N_RBF={n_rbf}"


def sensitivity_grid(task: str) -> Grid:
    """Tables 5.1-5.3: CTCO with beta_h in {0, 0.005, 0.01} x N_RBF in {1, 2, 3} x F."""

    def grid(hz: Sequence[float], seeds: tuple[int, ...], minutes: float) -> list[RunSpec]:
        return [
            RunSpec(
                "ctco", task, f, seeds, minutes, (("beta_h", b), ("n_rbf", n)), ctco_label(b, n)
            )
            for b in (0.0, 0.005, 0.01)
            for n in (1, 2, 3)
            for f in hz
        ]

    return grid


def comparison_grid(hz: Sequence[float], seeds: tuple[int, ...], minutes: float) -> list[RunSpec]:
    """Figure 5.3: the four methods on the three tasks at each frequency. Its caption says
    beta_h = 0.05, ten times the tables' middle value; CTCO runs with both."""
    runs = []
    for task in ("point_mass", "cheetah", "ball_in_cup"):
        for f in hz:
            for b in (0.005, 0.05):
                runs.append(
                    RunSpec(
                        "ctco",
                        task,
                        f,
                        seeds,
                        minutes,
                        (("beta_h", b), ("n_rbf", 3)),
                        ctco_label(b, 3),
                    )
                )
            for agent in ("sac", "figar", "dac"):
                runs.append(RunSpec(agent, task, f, seeds, minutes, (), agent))
    return runs


def obstacle_grid(hz: Sequence[float], seeds: tuple[int, ...], minutes: float) -> list[RunSpec]:
    """Figure 5.4: point_mass_obstacle, CTCO beta_h in {0, 0.005} x N_RBF in {1, 2, 3}, SAC,
    FiGAR-SAC."""
    runs = []
    for f in hz:
        for b in (0.0, 0.005):
            for n in (1, 2, 3):
                runs.append(
                    RunSpec(
                        "ctco",
                        "point_mass_obstacle",
                        f,
                        seeds,
                        minutes,
                        (("beta_h", b), ("n_rbf", n)),
                        ctco_label(b, n),
                    )
                )
        for agent in ("sac", "figar"):
            runs.append(RunSpec(agent, "point_mass_obstacle", f, seeds, minutes, (), agent))
    return runs


def trajectory_grid(hz: Sequence[float], seeds: tuple[int, ...], minutes: float) -> list[RunSpec]:
    """Figure 5.5 draws trajectories of trained FiGAR-SAC and CTCO (N_RBF 2, 3) from fig5_4."""
    wanted = {"figar", ctco_label(0.005, 2), ctco_label(0.005, 3)}
    return [r for r in obstacle_grid(hz, seeds, minutes) if r.label in wanted]


def ctco_and_sac(task: str, beta_h: float, n_rbf: int) -> Grid:
    """CTCO (one beta_h, N_RBF) and SAC on ``task`` at each frequency."""

    def grid(hz: Sequence[float], seeds: tuple[int, ...], minutes: float) -> list[RunSpec]:
        runs = []
        for f in hz:
            settings = (("beta_h", beta_h), ("n_rbf", n_rbf))
            label = ctco_label(beta_h, n_rbf)
            runs.append(RunSpec("ctco", task, f, seeds, minutes, settings, label))
            runs.append(RunSpec("sac", task, f, seeds, minutes, (), "sac"))
        return runs

    return grid


reacher_grid = ctco_and_sac("visual_reacher", 0.02, 2)
"""Figure 5.6: CTCO (beta_h 0.02, N_RBF 2) and SAC on the visual reacher, from images."""

halfcheetah_grid = ctco_and_sac("HalfCheetah-v5", 0.005, 3)
"""Figure 5.3's question on a task the thesis did not run: gymnasium's HalfCheetah-v5, CTCO
(the tables' beta_h 0.005, N_RBF 3) and SAC."""


DECISION_RATE_TARGET = 4.0
"""The learned beta_h's target in the ``decision_cost`` experiment, chosen before its runs: the
rate the fixed beta_h 0.005, N_RBF 3 runs reached at 30 task-minutes on point_mass (4.05 and
4.77 decisions per second at 50 and 500 Hz, Table 5.1's grid) and on cheetah (4.02 and 5.33,
Figure 5.3's seed 0)."""


def decision_cost_grid(
    hz: Sequence[float], seeds: tuple[int, ...], minutes: float
) -> list[RunSpec]:
    """CTCO (N_RBF 3) with a learned beta_h towards `DECISION_RATE_TARGET`, on point_mass and
    cheetah, against the fixed-beta_h cells of table5_1 and fig5_3."""
    settings = (("beta_h", "auto"), ("target_decision_rate", DECISION_RATE_TARGET), ("n_rbf", 3))
    label = f"ctco beta_h=auto N_RBF=3 target={DECISION_RATE_TARGET:g}/s"
    return [
        RunSpec("ctco", task, f, seeds, minutes, settings, label)
        for task in ("point_mass", "cheetah")
        for f in hz
    ]


INTERRUPT_EVERY = 0.02
"""The ``moving_target`` experiment's check interval (task seconds): one base step at 50 Hz,
ten at 500 Hz, the same checks in task time at both."""


def reacting_runs(
    task: str,
    hz: float,
    seeds: tuple[int, ...],
    minutes: float,
    settings: tuple[tuple[str, Any], ...],
    label: str,
    every: float,
    still: tuple[tuple[str, Any], ...],
    still_label: str,
) -> tuple[RunSpec, RunSpec, RunSpec]:
    """CTCO with ``settings`` on a moving ``task``: without interruption, with checks every
    ``every`` task seconds, and trained on the task standing still (task options ``still``)."""
    return (
        RunSpec("ctco", task, hz, seeds, minutes, settings, label),
        RunSpec(
            "ctco",
            task,
            hz,
            seeds,
            minutes,
            (*settings, ("interrupt_every", every)),
            f"{label} interrupt_every={every:g}",
        ),
        RunSpec("ctco", task, hz, seeds, minutes, settings, still_label, False, still),
    )


def moving_target_grid(
    hz: Sequence[float], seeds: tuple[int, ...], minutes: float
) -> list[RunSpec]:
    """CTCO (beta_h 0.005, N_RBF 3) without and with interruption, and SAC, on
    point_mass_moving; and CTCO trained on its static variant (``jump_every=inf``), whose saved
    policies benchmarks/interruption.py evaluates on the moving task with and without
    interruption (the thesis' limitation 6.1, measured)."""
    label = ctco_label(0.005, 3)
    runs = []
    for f in hz:
        plain, reacting, static = reacting_runs(
            "point_mass_moving",
            f,
            seeds,
            minutes,
            (("beta_h", 0.005), ("n_rbf", 3)),
            label,
            INTERRUPT_EVERY,
            (("jump_every", float("inf")),),
            f"{label} trained on the static target (jump_every=inf)",
        )
        sac = RunSpec("sac", "point_mass_moving", f, seeds, minutes, (), "sac")
        runs += [plain, reacting, sac, static]
    return runs


BAG_CHECK_EVERY = 0.04
"""The ``moving_bag`` experiment's check interval (task seconds): one base step at 25 Hz, the
visual reacher's slowest rate, where 0.02 s is not a whole number of steps; two at 50 Hz,
four at 100."""

SMALL_ENCODER = (("encoder_channels", 4), ("encoder_layers", 2), ("batch_size", 32))
"""Figure 5.6's reduced run: 2 convolutions of 4 channels (the thesis has 4 of 32), batch 32
(256): an update costs a tenth of the thesis' on one core."""


def moving_bag_grid(hz: Sequence[float], seeds: tuple[int, ...], minutes: float) -> list[RunSpec]:
    """Figure 5.6's reduced CTCO (beta_h 0.02, N_RBF 2, `SMALL_ENCODER`) on
    visual_reacher_moving (the bag gliding at 0.05 m/s) without and with interruption, and
    trained on the bag standing still (``bag_speed=0``), whose saved policy
    benchmarks/interruption.py evaluates on the moving bag with and without checks."""
    label = f"{ctco_label(0.02, 2)} small encoder"
    settings = (("beta_h", 0.02), ("n_rbf", 2), *SMALL_ENCODER)
    still = (("bag_speed", 0.0),)
    return [
        run
        for f in hz
        for run in reacting_runs(
            "visual_reacher_moving",
            f,
            seeds,
            minutes,
            settings,
            label,
            BAG_CHECK_EVERY,
            still,
            f"{label} trained on the still bag",
        )
    ]


def no_runs(hz: Sequence[float], seeds: tuple[int, ...], minutes: float) -> list[RunSpec]:
    return []


EXPERIMENTS: dict[str, Experiment] = {
    "table5_1": Experiment(
        "table5_1",
        "Table 5.1: CTCO on point_mass, beta_h x N_RBF x F",
        sensitivity_grid("point_mass"),
    ),
    "table5_2": Experiment(
        "table5_2", "Table 5.2: CTCO on cheetah, beta_h x N_RBF x F", sensitivity_grid("cheetah")
    ),
    "table5_3": Experiment(
        "table5_3",
        "Table 5.3: CTCO on ball_in_cup, beta_h x N_RBF x F",
        sensitivity_grid("ball_in_cup"),
    ),
    "fig5_3": Experiment(
        "fig5_3", "Figure 5.3: CTCO, SAC, FiGAR-SAC, DAC-PPO vs frequency", comparison_grid
    ),
    "fig5_4": Experiment(
        "fig5_4",
        "Figure 5.4: learning curves on point_mass_obstacle, 50 Hz",
        obstacle_grid,
        frequencies=(50.0,),
    ),
    "fig5_5": Experiment(
        "fig5_5",
        "Figure 5.5: action trajectories on point_mass_obstacle",
        trajectory_grid,
        frequencies=(50.0,),
        notes="the same runs as fig5_4's FiGAR and CTCO N_RBF 2, 3",
        folder="fig5_4",
    ),
    "fig4_2": Experiment(
        "fig4_2",
        "Figure 4.2: the RBF basis (N_RBF 3) and sampled options",
        no_runs,
        frequencies=(50.0,),
    ),
    "halfcheetah": Experiment(
        "halfcheetah",
        "Figure 5.3's question on gymnasium's HalfCheetah-v5 (not in the thesis): CTCO and SAC",
        halfcheetah_grid,
        frequencies=(50.0, 500.0),
        seeds=3,
        minutes=30.0,
    ),
    "decision_cost": Experiment(
        "decision_cost",
        "A learned beta_h (not in the thesis: its future work 6.1): one target decision rate",
        decision_cost_grid,
        frequencies=(50.0, 500.0),
        seeds=5,
        minutes=30.0,
    ),
    "moving_target": Experiment(
        "moving_target",
        "Options that react (not in the thesis: its limitation 6.1): a target that jumps",
        moving_target_grid,
        frequencies=(50.0, 500.0),
        seeds=5,
        minutes=30.0,
    ),
    "moving_bag": Experiment(
        "moving_bag",
        "Options that react on the visual reacher (not in the thesis: its limitation 6.1)",
        moving_bag_grid,
        frequencies=(25.0,),
        seeds=1,
        minutes=10.0,
    ),
    "fig5_6": Experiment(
        "fig5_6",
        "Figure 5.6: learning on the visual reacher",
        reacher_grid,
        frequencies=(25.0, 50.0, 100.0),
        seeds=5,
        minutes=100.0,
    ),
}


def experiment(name: str) -> Experiment:
    """The experiment ``name``, or a ValueError listing them."""
    if name not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    return EXPERIMENTS[name]
