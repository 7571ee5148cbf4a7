"""Published robot models as they are: a floating-base URDF or SDF with STL
meshes, no transmissions and effort limits, made ready for the welded-foot
plant without editing the user's file.

- STL and COLLADA meshes (which Drake 1.51 refuses for collision, and Meshcat does not
  show) are converted once to OBJ with trimesh, cached by content hash
  outside the user's folders; the model is then parsed from a rewritten copy
  in that cache whose mesh references are absolute paths.
- ``package://`` URLs resolve through the model's own package.xml files
  (at or above its folder) besides package://drake_ivc.
- Locked joints (robot.locked_joints, and every mimic joint) become fixed
  joints in that copy, their origin composed with the motion at the locked
  angle, so every plant built from it agrees (docs/method.md §11.1); a
  fixed joint loses a <mimic> tag, and a fixed or locked joint's <limit>
  counts for nothing. Effort limits are read from the file.
- The copy keeps the file's line numbers (each edit keeps its newlines), so
  a parser message about the copy names the user's file and line.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_ivc.errors import ModelError, ScenarioError

_MESH_REFERENCE = re.compile(r'(filename|file)="([^"]+)"|<uri>\s*([^<\s]+)\s*</uri>')


def mesh_cache_dir() -> Path:
    """Where converted meshes and rewritten models go (never the user's folders)."""
    root = os.environ.get("DRAKE_IVC_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "drake-ivc"
    )
    return Path(root) / "meshes"


def own_package_xmls(model_path: Path) -> list[Path]:
    """The package.xml files at or above the model's folder, nearest first
    (a model's package, and the collection it ships in)."""
    folders = [model_path.parent, *model_path.parent.parents]
    return [f / "package.xml" for f in folders if (f / "package.xml").is_file()]


def package_name(package_xml: Path) -> str | None:
    try:
        name = ET.parse(package_xml).getroot().find("name")
    except ET.ParseError:
        return None
    return name.text.strip() if name is not None and name.text else None


def package_names(package_xml: Path) -> list[str]:
    """The names a package folder answers to: its package.xml's <name> and
    the folder's own name (models often write the latter in their URLs,
    e.g. package://example-robot-data/...)."""
    names = [package_name(package_xml), package_xml.parent.name]
    return [n for i, n in enumerate(names) if n and n not in names[:i]]


@dataclass
class PreparedModel:
    """A model file ready for Drake's parser."""

    path: Path  # the file to parse: the user's, or a rewritten copy in the cache
    package_xmls: list  # the model's own packages, for the parser's map
    effort_limits: dict = field(default_factory=dict)  # joint name -> N·m (or N)
    converted_meshes: int = 0
    # Joints made fixed in the copy: name -> {"angle_deg" (or "position_m"), "why"}.
    locked_joints: dict = field(default_factory=dict)
    original: Path | None = None  # the user's file (path is its copy when they differ)


def did_you_mean(name: str, candidates) -> str:
    """' (did you mean 'x'?)' for the closest of ``candidates``, or ''."""
    close = difflib.get_close_matches(name, list(candidates), n=2, cutoff=0.7)
    if not close:
        return ""
    return " (did you mean " + " or ".join(repr(c) for c in close) + "?)"


def _resolve(reference: str, model_path: Path, packages: dict) -> Path | None:
    if reference.startswith("package://"):
        # package:///name/... (Talos's full URDFs) meant package://name/...
        name, _, rest = reference[len("package://") :].lstrip("/").partition("/")
        return packages[name] / rest if name in packages else None  # else: the parser's map
    if reference.startswith("file://"):
        return Path(reference[len("file://") :])
    if "://" in reference:
        return None
    return model_path.parent / reference


# Mesh formats Drake 1.51 cannot use for collision, converted to OBJ (COLLADA
# through trimesh's pycollada loader).
CONVERTED_MESH_SUFFIXES = (".stl", ".dae")
# Changes whenever the conversion does, so that no cached OBJ is stale.
_CONVERSION = "obj-2: collada unit and up axis"


# COLLADA's <up_axis> to Drake's z up (trimesh leaves the file's axes, and
# its <unit>, as they are; ROS's mesh loaders apply both).
_UP_TO_Z = {
    "Z_UP": np.eye(3),
    "Y_UP": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "X_UP": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
}


def _collada_transform(path: Path) -> np.ndarray:
    """The 4×4 transform that puts a COLLADA file in metres, z up."""
    root = ET.parse(path).getroot()
    ns = root.tag[: root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    unit = root.find(f"{ns}asset/{ns}unit")
    up = root.find(f"{ns}asset/{ns}up_axis")
    scale = float(unit.get("meter", 1.0)) if unit is not None else 1.0
    axis = up.text.strip() if up is not None and up.text else "Y_UP"  # COLLADA's default
    T = np.eye(4)
    T[:3, :3] = scale * _UP_TO_Z.get(axis, np.eye(3))
    return T


def _obj_for(stl: Path) -> Path:
    """The OBJ conversion of an STL or DAE file, made once (cached by its bytes)."""
    import trimesh

    # Keyed by the file's bytes and by how it is converted.
    digest = hashlib.sha256(_CONVERSION.encode() + stl.read_bytes()).hexdigest()[:20]
    out = mesh_cache_dir() / f"{stl.stem}-{digest}.obj"
    if not out.is_file():
        out.parent.mkdir(parents=True, exist_ok=True)
        mesh = trimesh.load(stl, force="mesh")
        if stl.suffix.lower() == ".dae":
            mesh.apply_transform(_collada_transform(stl))
        tmp = out.with_suffix(f".{os.getpid()}.tmp.obj")
        mesh.export(tmp)
        os.replace(tmp, out)
    return out


def _model_joints(root) -> list:
    """The model's joints: a URDF's top-level <joint> elements (a
    <transmission> names joints too), an SDF's every <joint>."""
    return root.findall("joint") if root.tag == "robot" else list(root.iter("joint"))


_MOVING = ("revolute", "continuous", "prismatic")


def _effort_limits(root, locked=()) -> dict:
    """URDF <joint><limit effort=…>; SDF <joint><axis><limit><effort>; of the
    joints that move (a fixed joint's <limit>, iCub's neck_yaw, is nothing)."""
    limits = {}
    for joint in _model_joints(root):
        name = joint.get("name")
        if joint.get("type") == "fixed" or name in locked:
            continue
        limit = joint.find("limit")
        if limit is not None and limit.get("effort") is not None:
            limits[name] = float(limit.get("effort"))
        effort = joint.find("axis/limit/effort")
        if effort is not None and effort.text:
            limits[name] = float(effort.text)
    return {k: v for k, v in limits.items() if v > 0 and v != float("inf")}


def _check_joints(root, model_path: Path) -> None:
    unsupported = [
        f"{j.get('name')} ({j.get('type')})"
        for j in _model_joints(root)
        if j.get("type") in ("planar", "ball", "screw", "universal", "gearbox")
    ]
    if unsupported:
        raise ModelError(
            f"model {model_path}: joints {', '.join(unsupported)} are not supported; "
            "use revolute, prismatic or fixed joints"
        )


def _floats(text, default) -> np.ndarray:
    return np.array([float(x) for x in text.split()]) if text else np.array(default, float)


def _locks(root, model_path: Path, locked_deg: dict) -> dict:
    """The joints to make fixed: name -> (value in the joint's unit, rad or
    m; the details' entry). The scenario's, then every moving mimic joint at
    multiplier·q_leader + offset, its leader at its locked value or at 0 (the
    model's zero, where the plants start unless told otherwise)."""
    joints = {j.get("name"): j for j in _model_joints(root)}
    if locked_deg and root.tag != "robot":
        raise ScenarioError(
            f"robot.locked_joints: model {model_path} is not a URDF; joints are locked in "
            "a URDF only"
        )
    moving = [name for name, j in joints.items() if j.get("type") in _MOVING]
    locks = {}
    for name, value in locked_deg.items():
        if name not in joints:
            raise ScenarioError(
                f"robot.locked_joints: the model has no joint {name!r}{did_you_mean(name, moving)}"
            )
        kind = joints[name].get("type")
        if kind not in _MOVING:
            raise ScenarioError(f"robot.locked_joints: joint {name!r} is {kind}, it cannot move")
        if not math.isfinite(float(value)):
            raise ScenarioError(f"robot.locked_joints: {name}: {value} is not finite")
        if kind == "prismatic":  # a slider is locked at a position, m
            locks[name] = (float(value), {"position_m": float(value), "why": "scenario"})
        else:
            locks[name] = (math.radians(value), {"angle_deg": float(value), "why": "scenario"})

    def value_of(name, seen=()):
        """The joint's locked value, or 0 where it moves freely."""
        if name in locks:
            return locks[name][0]
        joint = joints.get(name)
        mimic = joint.find("mimic") if joint is not None else None
        if mimic is None or joint.get("type") not in _MOVING or name in seen:
            return 0.0
        return float(mimic.get("multiplier", 1.0)) * value_of(
            mimic.get("joint"), (*seen, name)
        ) + float(mimic.get("offset", 0.0))

    for name, joint in joints.items():
        mimic = joint.find("mimic")
        if mimic is None or joint.get("type") not in _MOVING or name in locks:
            continue
        leader = mimic.get("joint")
        if leader not in joints:
            raise ModelError(
                f"model {model_path}: joint {name!r} mimics {leader!r}, which is not a joint "
                "of the model"
            )
        value = value_of(name)
        unit = ("position_m", value) if joint.get("type") == "prismatic" else (
            "angle_deg", math.degrees(value)
        )  # fmt: skip
        locks[name] = (value, {unit[0]: unit[1], "why": f"mimic of {leader}"})
    return locks


def _fixed_origin(joint, value) -> tuple[np.ndarray, np.ndarray]:
    """(xyz, rpy) of X_PC = X_PJ · (motion about or along the joint's axis by
    value): the joint's pose at that value as a fixed origin (URDF's rpy is
    Drake's RollPitchYaw)."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

    origin = joint.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, [0, 0, 0])
    rpy = _floats(origin.get("rpy") if origin is not None else None, [0, 0, 0])
    axis_element = joint.find("axis")
    axis = _floats(axis_element.get("xyz") if axis_element is not None else None, [1, 0, 0])
    axis = axis / np.linalg.norm(axis)
    X_PJ = RigidTransform(RollPitchYaw(rpy), xyz)
    if joint.get("type") == "prismatic":
        X_JC = RigidTransform(value * axis)
    else:
        X_JC = RigidTransform(RotationMatrix(AngleAxis(value, axis)), np.zeros(3))
    X_PC = X_PJ @ X_JC
    return X_PC.translation(), RollPitchYaw(X_PC.rotation()).vector()


def _spans(text: str, pattern: re.Pattern) -> list:
    """Matches of pattern outside XML comments."""
    comments = [m.span() for m in re.finditer(r"<!--.*?-->", text, re.DOTALL)]
    return [m for m in pattern.finditer(text) if not any(a <= m.start() < b for a, b in comments)]


def _joint_pattern(name: str) -> re.Pattern:
    # A model joint has a type attribute; a transmission's <joint> has none.
    quoted = re.escape(name)
    return re.compile(
        rf"<joint\b(?=[^>]*\btype\s*=)(?=[^>]*\bname\s*=\s*[\"']{quoted}[\"'])[^>]*>.*?</joint>",
        re.DOTALL,
    )


def _same_lines(old: str, new: str) -> str:
    """new, followed by the newlines old held (line numbers kept)."""
    return new + "\n" * old.count("\n")


def _rewrite_joints(text: str, root, locks: dict) -> str:
    """Each locked joint as a fixed joint at its locked pose; the <mimic> tag
    of every fixed joint dropped (Drake refuses a 0-DOF joint that mimics)."""
    fmt = lambda v: " ".join(repr(float(x)) for x in v)  # noqa: E731 - every digit kept
    for joint in _model_joints(root):
        name = joint.get("name")
        if name in locks:
            xyz, rpy = _fixed_origin(joint, locks[name][0])
            parent, child = joint.find("parent").get("link"), joint.find("child").get("link")
            new = (
                f'<joint name="{name}" type="fixed"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/></joint>'
            )
        elif joint.get("type") == "fixed" and joint.find("mimic") is not None:
            new = None
        else:
            continue
        (match,) = _spans(text, _joint_pattern(name))[:1] or [None]
        if match is None:
            continue  # written in a way this search does not find: the parser decides
        old = match.group(0)
        if new is None:
            new = re.sub(r"<mimic\b[^>]*/>|<mimic\b.*?</mimic>", "", old, flags=re.DOTALL)
            new = new.replace("\n", " ")
        text = text[: match.start()] + _same_lines(old, new) + text[match.end() :]
    return _drop_stray_transmissions(text, root, locks)


def _unique_materials(text: str, root) -> str:
    """Materials as Drake reads them, in one pass: every coloured material
    defined first, on the <robot> tag's line (Talos's full URDFs define them
    at the end, after their use; ROS's parser reads the whole file), a
    top-level definition moved there, one never defined grey; a definition
    in a visual with another colour renamed (Talos gives DarkGrey two), the
    colour only painting it."""
    pattern = re.compile(
        r'(<material\b[^>]*\bname\s*=\s*")([^"]+)("[^>]*>\s*<color\b[^>]*\brgba\s*=\s*")'
        r'([^"]+)"[^>]*/>\s*</material>',
        re.DOTALL,
    )
    head = re.search(r"<robot\b[^>]*>", text)
    if head is None:
        return text
    matches = _spans(text, pattern)
    top = {
        m.get("name"): " ".join(m.find("color").get("rgba").split())
        for m in root.findall("material")
        if m.find("color") is not None and m.find("color").get("rgba")
    }
    colour = dict(top)
    for match in matches:
        colour.setdefault(match.group(2), " ".join(match.group(4).split()))
    depth = _depths(text)
    out, end = [], 0
    for match in matches:
        name, rgba = match.group(2), " ".join(match.group(4).split())
        if depth(match.start()) == 1 and name in top:  # moved to the head
            out.append(text[end : match.start()] + _same_lines(match.group(0), ""))
            end = match.end()
        elif rgba != colour[name]:
            k = 2
            while colour.setdefault(f"{name}_{k}", rgba) != rgba:
                k += 1
            out.append(text[end : match.start(2)] + f"{name}_{k}")
            end = match.end(2)
    text = "".join(out) + text[end:]
    # One named and never defined (talos_reduced_corrected's FlatBlack): grey.
    textured = {m.get("name") for m in root.iter("material") if m.find("texture") is not None}
    for m in root.iter("material"):
        if m.get("name") and m.get("name") not in colour and m.get("name") not in textured:
            colour[m.get("name")] = "0.5 0.5 0.5 1"
    defined = "".join(
        f'<material name="{name}"><color rgba="{rgba}"/></material>'
        for name, rgba in colour.items()
    )
    return text[: head.end()] + defined + text[head.end() :]


def _depths(text: str):
    """position -> how many elements are open there (1 inside <robot>)."""
    tags = [
        (m.start(), -1 if m.group(1) else (0 if m.group(3) else 1))
        for m in re.finditer(r"<(/)?([A-Za-z_][\w:.-]*)\b[^>]*?(/)?>", text)
        if not text.startswith("<!--", m.start())
    ]
    comments = [m.span() for m in re.finditer(r"<!--.*?-->", text, re.DOTALL)]
    tags = [(p, d) for p, d in tags if not any(a <= p < b for a, b in comments)]
    import bisect

    positions = [p for p, _ in tags]
    levels, level = [], 0
    for _, d in tags:
        level += d
        levels.append(level)

    def depth(position):
        k = bisect.bisect_left(positions, position)
        return levels[k - 1] if k else 0

    return depth


def _drop_stray_transmissions(text: str, root, locks) -> str:
    """A transmission of a locked joint, or of none the model has, drives
    nothing (Talos's left-arm file names the arm's first joint, absent)."""
    joints = {j.get("name") for j in _model_joints(root)} - set(locks)
    pattern = re.compile(r"<transmission\b.*?</transmission>", re.DOTALL)
    for match in reversed(_spans(text, pattern)):
        element = ET.fromstring(match.group(0))
        if any(j.get("name") not in joints for j in element.iter("joint")):
            old = match.group(0)
            text = text[: match.start()] + _same_lines(old, "") + text[match.end() :]
    return text


def prepare_model(model_path: Path, locked_deg: dict | None = None) -> PreparedModel:
    """Reads the model file, refuses what cannot run, locks the joints asked
    (name -> deg, or m for a slider) and every mimic joint, converts its STL
    meshes, and returns what to parse."""
    text = model_path.read_text()
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise ModelError(f"cannot load model {model_path}: not valid XML ({e})") from None
    _check_joints(root, model_path)
    locks = _locks(root, model_path, dict(locked_deg or {}))
    package_xmls = own_package_xmls(model_path)
    packages = {}
    for xml in package_xmls:
        for name in package_names(xml):
            packages.setdefault(name, xml.parent)
    from drake_ivc.robots.loading import our_packages

    # A copy of a published model elsewhere still names its package.
    for name, folder in our_packages().items():
        packages.setdefault(name, folder)
    converted = 0

    def rewrite(match):
        nonlocal converted
        reference = match.group(2) or match.group(3)
        target = _resolve(reference, model_path, packages)
        if target is None or not target.is_file():
            return match.group(0)
        if target.suffix.lower() in CONVERTED_MESH_SUFFIXES:
            target = _obj_for(target)
            converted += 1
        target = target.resolve()
        return f'{match.group(1)}="{target}"' if match.group(2) else f"<uri>{target}</uri>"

    rewritten = _rewrite_joints(text, root, locks) if root.tag == "robot" else text
    if root.tag == "robot":
        rewritten = _unique_materials(rewritten, root)
    edited = rewritten != text
    rewritten = _MESH_REFERENCE.sub(rewrite, rewritten)
    limits = _effort_limits(root, locks)
    details = {name: entry for name, (_, entry) in locks.items()}
    if converted == 0 and not edited:
        return PreparedModel(model_path, package_xmls, limits, locked_joints=details)
    digest = hashlib.sha256(rewritten.encode()).hexdigest()[:20]
    copy = mesh_cache_dir() / f"{model_path.stem}-{digest}{model_path.suffix}"
    if not copy.is_file():
        copy.parent.mkdir(parents=True, exist_ok=True)
        tmp = copy.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(rewritten)
        os.replace(tmp, copy)
    return PreparedModel(copy, package_xmls, limits, converted, details, model_path)
