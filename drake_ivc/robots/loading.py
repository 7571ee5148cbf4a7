"""Parsing a robot model into a MultibodyPlant, with clear errors."""

from __future__ import annotations

import contextlib
import logging
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import PackageMap, Parser

from drake_ivc.errors import ModelError, ScenarioError


def _sdf_dir() -> Path:
    """sdf/ beside the package in a checkout; drake_ivc.sdf when installed."""
    package = Path(__file__).resolve().parent.parent
    checkout = package.parent / "sdf"
    if (checkout / "package.xml").is_file():
        return checkout
    return package / "sdf"  # pyproject maps sdf/ there


SDF_DIR = _sdf_dir()


def _example_robot_data_xml() -> Path | None:
    """example-robot-data's package.xml (package example_robot_descriptions),
    where its wheel installs it: <site-packages>/cmeel.prefix/share/."""
    for entry in map(Path, sys.path):
        xml = entry / "cmeel.prefix" / "share" / "example-robot-data" / "package.xml"
        if xml.is_file():
            return xml
    return None


def _add_our_packages(packages: PackageMap) -> None:
    packages.AddPackageXml(str(SDF_DIR / "package.xml"))
    xml = _example_robot_data_xml()
    if xml is not None:
        _add_package(packages, xml)


def our_packages() -> dict:
    """Package name -> folder of the packages added here (drake_ivc's sdf/,
    example-robot-data where installed): a model's mesh URLs into them are
    converted like its own."""
    from drake_ivc.robots.published import package_names

    folders = {}
    xmls = [SDF_DIR / "package.xml", _example_robot_data_xml()]
    for xml in [x for x in xmls if x is not None and x.is_file()]:
        for name in package_names(xml):
            folders.setdefault(name, xml.parent)
    return folders


def make_package_map() -> PackageMap:
    """Drake's default packages, package://drake_ivc (the sdf/ folder) and
    package://example-robot-data (published robots; its package.xml's name
    example_robot_descriptions too) when installed."""
    packages = PackageMap()
    _add_our_packages(packages)
    return packages


def make_parser(plant) -> Parser:
    """A Parser that resolves package://drake_ivc/<file> to sdf/<file>."""
    parser = Parser(plant)
    _add_our_packages(parser.package_map())
    return parser


def resolve_model_path(model_file: str) -> Path | None:
    """The file behind a scenario's robot.model_file (None for a URL of a
    package that is not known here)."""
    prefix = "package://drake_ivc/"
    if model_file.startswith(prefix):
        return SDF_DIR / model_file[len(prefix) :]
    if "://" in model_file:
        packages = make_package_map()
        name, _, rest = model_file.partition("://")[2].partition("/")
        return Path(packages.GetPath(name)) / rest if packages.Contains(name) else None
    return Path(model_file)


@dataclass
class ParsedRobot:
    """What parse_robot added: the model instance, the file's effort limits
    and the joints locked in the parsed copy."""

    instance: object  # ModelInstanceIndex
    effort_limits: dict = field(default_factory=dict)  # joint name -> N·m (or N)
    locked_joints: dict = field(default_factory=dict)  # name -> {"angle_deg", "why"}


# Drake's parser warnings that say what this package does anyway: joint
# friction is ignored (the plant has none), and every joint gets its own
# actuator (a non-simple transmission is ignored). They reach Python through
# the "drake" logger (spdlog), not the warnings module.
_KNOWN_PARSER_WARNINGS = (
    "MultibodyPlant does not currently support non-zero joint friction",
    "Drake only supports 'SimpleTransmission'",
)


class _ParserMessages(logging.Filter):
    """During a parse: drops the known warnings, and names the user's file
    where a message names its rewritten copy (same lines)."""

    def __init__(self, copy: Path | None, original: Path | None):
        super().__init__()
        self._copy, self._original = copy, original

    def filter(self, record) -> bool:
        message = record.getMessage()
        if any(known in message for known in _KNOWN_PARSER_WARNINGS):
            return False
        if self._copy is not None and str(self._copy) in message:
            record.msg, record.args = message.replace(str(self._copy), str(self._original)), ()
        return True


@contextlib.contextmanager
def _parser_messages(copy=None, original=None):
    drake = logging.getLogger("drake")
    messages = _ParserMessages(copy, original)
    drake.addFilter(messages)
    try:
        yield
    finally:
        drake.removeFilter(messages)


def parse_robot(
    plant, *, model_file: str, stance_foot_body: str, locked_joints: dict | None = None
) -> ParsedRobot:
    """Adds the robot to an unfinalized plant, from the user's file as it is
    (a published model's STL meshes converted, its own package.xml used, the
    joints in ``locked_joints`` (name -> deg) and its mimic joints locked)."""
    from drake_ivc.robots.published import did_you_mean, prepare_model

    parser = make_parser(plant)
    prepared = None
    try:
        if model_file.startswith("package://drake_ivc/"):
            if locked_joints:
                raise ScenarioError(
                    "robot.locked_joints: the built-in models have no joint to lock "
                    "(locked joints are for a URDF model file)"
                )
            with _parser_messages():
                models = parser.AddModels(url=model_file)
        else:
            path = resolve_model_path(model_file)
            if path is None or not path.is_file():
                raise ModelError(f"model file not found: {model_file}")
            prepared = prepare_model(path, locked_joints)
            for package_xml in prepared.package_xmls:
                _add_package(parser.package_map(), package_xml)
            with _parser_messages(prepared.path, prepared.original):
                models = parser.AddModels(file_name=str(prepared.path))
    except (ModelError, ScenarioError):
        raise
    except Exception as e:  # noqa: BLE001 - Drake's parser raises RuntimeError/ValueError
        # The whole message, on one line, naming the user's file: the copy
        # keeps its lines.
        message = " ".join(str(e).split())
        if prepared is not None and prepared.original is not None:
            message = message.replace(str(prepared.path), str(prepared.original))
        raise ModelError(f"cannot load model {model_file}: {message}") from None
    if len(models) != 1:
        raise ModelError(f"model {model_file} must hold exactly one model, found {len(models)}")
    if not plant.HasBodyNamed(stance_foot_body, models[0]):
        from drake_ivc.robots.upright import candidate_feet

        bodies = [plant.get_body(b).name() for b in plant.GetBodyIndices(models[0])]
        candidates = candidate_feet(plant, models[0])
        raise ModelError(
            f"model {model_file} has no stance-foot body named {stance_foot_body!r}"
            + did_you_mean(stance_foot_body, bodies)
            + (f"; candidate stance feet: {', '.join(candidates)}" if candidates else "")
        )
    return ParsedRobot(
        models[0],
        prepared.effort_limits if prepared else {},
        prepared.locked_joints if prepared else {},
    )


def _add_package(packages, package_xml: Path) -> None:
    from drake_ivc.robots.published import package_names

    for name in package_names(package_xml):
        if not packages.Contains(name):
            packages.Add(name, str(package_xml.parent))


def check_fixed_base(plant, *, model_file: str, stance_foot_body: str) -> None:
    """After Finalize: the stance foot is welded to the world, every joint is
    actuated one-to-one, and q̇ = v (so that q̈ = u)."""
    foot = plant.GetBodyByName(stance_foot_body)
    if plant.num_positions() != plant.num_velocities():
        raise ModelError(
            f"model {model_file}: has a floating or ball joint (nq != nv); the stance foot "
            f"{stance_foot_body!r} must be welded to the world"
        )
    if not plant.IsAnchored(foot):
        raise ModelError(
            f"model {model_file}: stance foot {stance_foot_body!r} is not welded to the world"
        )
    if plant.num_velocities() == 0:
        raise ModelError(f"model {model_file}: has no joints to control")
    B = plant.MakeActuationMatrix()
    if B.shape[0] != B.shape[1] or not np.allclose(B @ B.T, np.eye(B.shape[0])):
        raise ModelError(
            f"model {model_file}: every joint must have exactly one actuator "
            f"(found {plant.num_actuators()} actuators for {plant.num_velocities()} joints)"
        )


def ankle_position(plant, plant_context, stance_foot_body: str) -> np.ndarray:
    """World position of the first joint on the stance foot (the ankle),
    whichever way the model writes it (a foot-rooted tree has the foot as
    the joint's parent, a pelvis-rooted one as its child), on the foot or on
    a body welded to it (e.g. iCub's sole frame under its force sensor)."""
    from drake_ivc.robots.stance import rigid_foot

    foot = {body.index() for body, _ in rigid_foot(plant, plant.GetBodyByName(stance_foot_body))}
    for joint_index in plant.GetJointIndices():
        joint = plant.get_joint(joint_index)
        if joint.num_velocities() == 0:
            continue
        if joint.parent_body().index() in foot:
            return joint.frame_on_parent().CalcPoseInWorld(plant_context).translation()
        if joint.child_body().index() in foot:
            return joint.frame_on_child().CalcPoseInWorld(plant_context).translation()
    raise ModelError(f"no joint is attached to the stance foot {stance_foot_body!r}")
