"""Typed errors: every bad input surfaces as one of these, with a message
that names the problem (the CLI prints it on one line and exits with 2)."""


class DrakeIvcError(Exception):
    """Base class of every error this package raises on bad input."""


class ScenarioError(DrakeIvcError):
    """An unknown scenario, unknown key, or a value of the wrong type/range."""


class ModelError(DrakeIvcError):
    """A missing or malformed model file, or a model missing a named body."""


class PolygonError(DrakeIvcError):
    """A sole polygon that is not convex, too small, or does not enclose the
    ankle's projection."""
