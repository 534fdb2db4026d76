"""Agents: they decide; the shared loop executes, stores and learns."""

from ctco.agents.base import Agent, OffPolicyAgent
from ctco.agents.ctco import CTCO, CTCOConfig, Option
from ctco.agents.dac import DAC, DACConfig
from ctco.agents.figar import FiGAR, FiGARConfig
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
