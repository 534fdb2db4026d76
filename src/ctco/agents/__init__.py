"""Agents: they decide; the shared loop executes, stores and learns.

Importing them sets JAX up as the command line does (`ctco.core.jax_cache`): the persistent
compilation cache, so that a second process that builds the same agent skips most of its
compilation (``CTCO_JAX_CACHE=0`` keeps it off), and CPU computations run on the calling thread.
"""

from ctco.core.jax_cache import configure_jax

configure_jax()

# ruff: noqa: E402  (JAX is configured before it computes anything)

from ctco.agents.base import Agent
from ctco.agents.ctco import CTCO, CTCOConfig, Option
from ctco.agents.dac import DAC, DACConfig
from ctco.agents.figar import FiGAR, FiGARConfig
from ctco.agents.off_policy import OffPolicyAgent
from ctco.agents.random_options import RandomOptions
from ctco.agents.sac import SAC, SACConfig

AGENTS: dict[str, type[Agent]] = {"ctco": CTCO, "sac": SAC, "figar": FiGAR, "dac": DAC}

__all__ = [
    "AGENTS",
    "CTCO",
    "DAC",
    "SAC",
    "Agent",
    "CTCOConfig",
    "DACConfig",
    "FiGAR",
    "FiGARConfig",
    "OffPolicyAgent",
    "Option",
    "RandomOptions",
    "SACConfig",
]
