"""The package list, the one thing pyproject.toml cannot say here: every
package under drake_ivc/ is found (a hand-written list once left out
drake_ivc.limit, and an installed copy could not run ``drake-ivc limit``),
and the models' folder sdf/, top level by the project's layout, ships inside
the package as drake_ivc.sdf (a package-dir mapping does not combine with
pyproject's package discovery). Everything else is in pyproject.toml."""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["drake_ivc", "drake_ivc.*"]), "drake_ivc.sdf"],
    package_dir={"drake_ivc.sdf": "sdf"},
)
