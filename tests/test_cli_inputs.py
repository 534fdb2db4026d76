"""No argument list gives a Python traceback: every subcommand either runs, or says what was
wrong in one line (exit code 2). A property test over argument lists built from each
subcommand's own flags and a pool of odd values.

The expensive work (training, sweeps, episodes, benchmarks) is replaced by a marker that ends
the command once its arguments have passed every check before it."""

import argparse

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from ctco import cli  # noqa: E402

VALUES = [
    "0", "1", "-1", "2.5", "nan", "inf", "1e9", "50", "500", "0-4", "5-2", "0,2", "x", "",
    "point_mass", "cheetah", "ctco", "sac", "beta_h=0.01", "beta_h=-1", "n_rbf=0", "hidden=",
    "images=false", "colour=red", "table5_1", "fig5_3", "runs/none", "results/sweeps/none",
    "README.md", "--", "-",
]  # fmt: skip


class ReachedError(Exception):
    """The command got past its checks to the work itself."""


def reached(*args, **kwargs):
    raise ReachedError


def subcommands():
    parser = cli.build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: sub for name, sub in action.choices.items() if name != "tasks"}


SUBCOMMANDS = subcommands()


def flags(sub):
    return [s for a in sub._actions for s in a.option_strings if s not in ("-h", "--help")]


GOOD = {
    "random": ["--task", "point_mass", "--hz", "50"],
    "train": ["--task", "point_mass_dense", "--minutes", "0.1"],
    "eval": ["runs/none"],
    "sweep": ["table5_1", "--dry-run"],
    "report": ["results/sweeps/none"],
    "archive": ["runs/none", "results/none"],
    "bench": ["--quick"],
    "demo": ["--minutes", "0.1"],
    "settings": ["ctco"],
}
"""An argument list that passes each subcommand's checks: half the lists start from one, so
that the odd values reach the checks behind the parser's."""


@st.composite
def argument_lists(draw):
    name = draw(st.sampled_from(sorted(SUBCOMMANDS)))
    pairs = st.tuples(st.sampled_from(flags(SUBCOMMANDS[name])), st.sampled_from(VALUES))
    start = GOOD.get(name, []) if draw(st.booleans()) else []
    tail = [token for pair in draw(st.lists(pairs, max_size=4)) for token in pair]
    loose = draw(st.lists(st.sampled_from(VALUES), max_size=2))
    return [name, *start, *tail, *loose]


@pytest.fixture
def no_work(monkeypatch, tmp_path):
    """Everything up to the work runs as it is; the work itself is the marker."""
    from ctco.agents import base
    from ctco.core.config import make_config
    from ctco.experiments import bench, sweep
    from ctco.training import evaluate

    def checked_agent(self, env, seed=0, *, seeds=None, hz=None, **config):
        make_config(self.config_class, config)
        base.population_envs(env, base.check_seeds([seed] if seeds is None else seeds), hz)
        raise ReachedError

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(base.Agent, "__init__", checked_agent)
    monkeypatch.setattr(base.Agent, "load", classmethod(reached))
    monkeypatch.setattr(sweep, "run_sweep", reached)
    monkeypatch.setattr(evaluate, "run_episode", reached)
    monkeypatch.setattr(bench, "run", reached)


@settings(
    max_examples=600,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(argv=argument_lists())
@example(argv=["archive", "--models", "--", "--models", "--"])  # argparse: dest=[]
def test_no_argument_list_gives_a_traceback(no_work, argv, capsys):
    try:
        code = cli.main(argv)
    except ReachedError:
        hypothesis.event("reached the work")
        return
    except SystemExit as exit:  # argparse: a usage line and one error line
        hypothesis.event("refused by the parser")
        assert exit.code in (0, 2), argv
        return
    hypothesis.event(f"returned {code}")
    assert code in (0, 1, 2), argv
    err = capsys.readouterr().err
    assert "Traceback" not in err, (argv, err)
