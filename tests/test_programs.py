"""Compiled programs shared by the agents of one configuration (`ctco.agents.programs`)."""

import jax
import numpy as np

from ctco.agents import CTCO, DAC, SAC
from ctco.agents.programs import program_key


def test_agents_of_one_configuration_share_their_programs_and_others_do_not():
    small = {"hidden": (8, 8), "batch_size": 4}
    first = CTCO("point_mass_dense", hz=50, seeds=[0], **small)
    again = CTCO("point_mass_dense", hz=50, seeds=[1, 2], **small)  # other seeds: the same
    assert again.learner is first.learner and again._act is first._act
    others = [
        CTCO("point_mass_dense", hz=100, seed=0, **small),  # another rate (dt)
        CTCO("point_mass_dense", hz=50, seed=0, hidden=(8, 4), batch_size=4),  # settings
        CTCO("point_mass_obstacle", hz=50, seed=0, **small),  # another action box
        SAC("point_mass_dense", hz=50, seed=0, **small),  # another agent
    ]
    assert len({program_key(a) for a in [first, *others]}) == 5
    assert all(a.learner is not first.learner for a in others)
    # shared programs, each seed's own parameters: seed 0 again starts where seed 0 did
    same_seed = CTCO("point_mass_dense", hz=50, seed=0, **small)
    for a, b in zip(jax.tree.leaves(first.state), jax.tree.leaves(same_seed.state), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    weights = [np.asarray(jax.tree.leaves(x.state.actor)[-1]) for x in (first, again)]
    assert not np.array_equal(weights[0][0], weights[1][0])  # seed 0 against seed 1


def test_dac_agents_of_one_configuration_share_their_programs():
    first = DAC("point_mass_dense", hz=50, seed=0, hidden=(8, 8))
    again = DAC("point_mass_dense", hz=50, seed=0, hidden=(8, 8))
    other = DAC("point_mass_dense", hz=50, seed=0, hidden=(8, 4))
    assert again._update is first._update and again._act is first._act
    assert other._update is not first._update
    for a, b in zip(jax.tree.leaves(first.state), jax.tree.leaves(again.state), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
