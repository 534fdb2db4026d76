"""Agents: they decide; the shared loop executes, stores and learns."""

from ctco.agents.random_options import RandomOptions

__all__ = ["RandomOptions"]
