"""drake-ivc: invariance control for one-foot balance, on Drake."""

__version__ = "0.1.0"
