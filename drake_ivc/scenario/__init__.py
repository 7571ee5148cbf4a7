"""Scenarios: the module scenario.py, moved whole into schema.py on the way
to a package split by job; this re-exports its names meanwhile."""

from drake_ivc.scenario.schema import *  # noqa: F403
