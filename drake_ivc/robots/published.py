"""Published robot models as they are: a floating-base URDF or SDF with STL
meshes, no transmissions and effort limits, made ready for the welded-foot
plant without editing the user's file.

- STL and COLLADA meshes (which Drake 1.51 refuses for collision, and Meshcat does not
  show) are converted once to OBJ with trimesh, cached by content hash
  outside the user's folders; the model is then parsed from a rewritten copy
  in that cache whose mesh references are absolute paths.
- ``package://`` URLs resolve through the model's own package.xml files
  (at or above its folder) besides package://drake_ivc.
- Mimic joints are refused with one line (Drake 1.51 ignores their
  constraint on a continuous plant); effort limits are read from the file.
"""

from __future__ import annotations

import hashlib
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_ivc.errors import ModelError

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


def _resolve(reference: str, model_path: Path, packages: dict) -> Path | None:
    if reference.startswith("package://"):
        name, _, rest = reference[len("package://") :].partition("/")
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


def _effort_limits(root) -> dict:
    """URDF <joint><limit effort=…>; SDF <joint><axis><limit><effort>."""
    limits = {}
    for joint in root.iter("joint"):
        name = joint.get("name")
        limit = joint.find("limit")
        if limit is not None and limit.get("effort") is not None:
            limits[name] = float(limit.get("effort"))
        effort = joint.find("axis/limit/effort")
        if effort is not None and effort.text:
            limits[name] = float(effort.text)
    return {k: v for k, v in limits.items() if v > 0 and v != float("inf")}


def _check_joints(root, model_path: Path) -> None:
    mimics = [j.get("name") for j in root.iter("joint") if j.find("mimic") is not None]
    if mimics:
        raise ModelError(
            f"model {model_path}: mimic joints {', '.join(mimics)} are not supported (Drake "
            "ignores their constraint on a continuous plant); use a model variant without them"
        )
    unsupported = [
        f"{j.get('name')} ({j.get('type')})"
        for j in root.iter("joint")
        if j.get("type") in ("planar", "ball", "screw", "universal", "gearbox")
    ]
    if unsupported:
        raise ModelError(
            f"model {model_path}: joints {', '.join(unsupported)} are not supported; "
            "use revolute, prismatic or fixed joints"
        )


def prepare_model(model_path: Path) -> PreparedModel:
    """Reads the model file, refuses what cannot run, converts its STL
    meshes, and returns what to parse."""
    text = model_path.read_text()
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise ModelError(f"cannot load model {model_path}: not valid XML ({e})") from None
    _check_joints(root, model_path)
    package_xmls = own_package_xmls(model_path)
    packages = {}
    for xml in package_xmls:
        for name in package_names(xml):
            packages.setdefault(name, xml.parent)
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

    rewritten = _MESH_REFERENCE.sub(rewrite, text)
    limits = _effort_limits(root)
    if converted == 0:
        return PreparedModel(model_path, package_xmls, limits)
    digest = hashlib.sha256(rewritten.encode()).hexdigest()[:20]
    copy = mesh_cache_dir() / f"{model_path.stem}-{digest}{model_path.suffix}"
    if not copy.is_file():
        copy.parent.mkdir(parents=True, exist_ok=True)
        copy.write_text(rewritten)
    return PreparedModel(copy, package_xmls, limits, converted)
