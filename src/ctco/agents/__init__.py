"""Agents: they decide; the shared loop executes, stores and learns."""

from ctco.agents.base import Agent, OffPolicyAgent
from ctco.agents.ctco import CTCO, CTCOConfig, Option
from ctco.agents.random_options import RandomOptions

AGENTS: dict[str, type[Agent]] = {"ctco": CTCO}

__all__ = ["AGENTS", "CTCO", "Agent", "CTCOConfig", "OffPolicyAgent", "Option", "RandomOptions"]
