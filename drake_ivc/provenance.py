"""What determines a result, as digests: the resolved scenario, the bytes of
the model file and of every file it references, the source of the modules a
run imports, and the versions of Drake, numpy and Python. Stored runs and the
report's experiments are keyed by these, so a cached result is reused only
while all of them are unchanged."""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import platform
import xml.etree.ElementTree as ET
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
# The package this process runs (PACKAGE_DIR may be pointed elsewhere).
_RUNNING_DIR = PACKAGE_DIR
# Its source files' bytes as this process first read them: path -> bytes.
_SOURCES: dict[Path, bytes] = {}
# The modules a single run imports (their closure): what decides its numbers.
SIMULATION_MODULE = "drake_ivc.simulation"


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def source_bytes(path: Path) -> bytes:
    """A source file's bytes. For a module of the package this process runs,
    as the process first read them, which is the code it runs: a module is
    imported once, so an edit to its file later (another checkout's work, an
    editor) changes nothing this process computes, and must not change the
    keys it computes either (a stored result would be recomputed with the
    old code, or stored under the new code's key). A new process reads the
    edit. Other files (a copy of the package) are read as they are now."""
    path = Path(path).resolve()
    if not path.is_relative_to(_RUNNING_DIR):
        return path.read_bytes()
    if path not in _SOURCES:
        _SOURCES[path] = path.read_bytes()
    return _SOURCES[path]


def _module_file(name: str, root: Path) -> Path | None:
    parts = name.split(".")[1:]
    base = root.joinpath(*parts)
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _imported_modules(path: Path, package: str) -> set[str]:
    """drake_ivc modules that a file imports anywhere (functions included)."""
    names = set()
    for node in ast.walk(ast.parse(source_bytes(path), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names if a.name.split(".")[0] == package)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] == package:
                names.add(node.module)
                # `from drake_ivc.x import y` may name a submodule y.
                names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def import_closure(module: str, *, root: Path | None = None) -> dict[str, Path]:
    """The package's modules that importing ``module`` runs, with their files
    (parent packages' __init__ included); ``root`` is the package's folder."""
    root = root or PACKAGE_DIR
    package = module.split(".")[0]
    found: dict[str, Path] = {}
    todo = [module]
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for k in range(1, len(parts) + 1):  # the parents run first
            prefix = ".".join(parts[:k])
            path = _module_file(prefix, root)
            if path is None or prefix in found:
                continue
            found[prefix] = path
            todo.extend(_imported_modules(path, package) - set(found))
    return found


def source_digest(module: str = SIMULATION_MODULE, *, root: Path | None = None) -> str:
    """A digest of the source of ``module``'s import closure."""
    closure = import_closure(module, root=root)
    return _sha(
        json.dumps(
            {name: _sha(source_bytes(path)) for name, path in sorted(closure.items())}
        ).encode()
    )


def module_digest(module: str) -> str:
    """source_digest for a module of this package; for another (a controller
    mode registered by import path), the digest of its file and of the
    closure of the package's modules it imports."""
    if module.split(".")[0] == PACKAGE_DIR.name:
        return source_digest(module)
    import importlib.util

    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        raise ValueError(f"module_digest: cannot find module {module!r}")
    path = Path(spec.origin)
    inner = sorted(_imported_modules(path, PACKAGE_DIR.name))
    return _sha(json.dumps([_sha(source_bytes(path)), [source_digest(m) for m in inner]]).encode())


@functools.lru_cache(maxsize=1)
def _versions() -> tuple:
    return tuple(sorted(_read_versions().items()))


def versions() -> dict:
    return dict(_versions())


def _read_versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    import numpy

    try:
        drake = version("drake")
    except PackageNotFoundError:  # a source build of pydrake
        drake = "unknown"
    return {
        "drake": drake,
        "numpy": numpy.__version__,
        "python": platform.python_version(),
    }


def _package_map(model_path: Path):
    """Our package (package://drake_ivc), Drake's, and the model's own
    packages (as the parser sees them: robots.loading.parse_robot)."""
    from drake_ivc.robots.loading import make_package_map
    from drake_ivc.robots.published import own_package_xmls, package_names

    packages = make_package_map()
    for package_xml in own_package_xmls(model_path):
        for name in package_names(package_xml):
            if not packages.Contains(name):
                packages.Add(name, str(package_xml.parent))
    return packages


def _resolve(reference: str, base: Path, packages) -> Path | None:
    for scheme in ("package://", "model://"):
        if reference.startswith(scheme):
            name, _, rest = reference[len(scheme) :].partition("/")
            if not packages.Contains(name):
                return None
            return Path(packages.GetPath(name)) / rest
    if reference.startswith("file://"):
        return Path(reference[len("file://") :])
    if "://" in reference:
        return None
    return base / reference


def _references(path: Path) -> list[str]:
    """File references in an SDF, URDF or MJCF file: <uri> elements and
    filename/file attributes (meshes, includes, textures)."""
    try:
        tree = ET.parse(path)
    except (ET.ParseError, OSError):
        return []
    found = []
    for element in tree.iter():
        if element.tag == "uri" and element.text:
            found.append(element.text.strip())
        for attribute in ("filename", "file"):
            if attribute in element.attrib:
                found.append(element.attrib[attribute].strip())
    return found


def model_digest(model_file: str) -> str:
    """A digest of the model file's bytes and of every file it references,
    recursively (a missing one counts by its name)."""
    from drake_ivc.robots.loading import resolve_model_path

    start = resolve_model_path(model_file)
    if start is None or not start.is_file():
        return _sha(f"missing:{model_file}".encode())
    packages = _package_map(start)
    digests, todo, seen = {}, [start], set()
    while todo:
        path = todo.pop()
        key = str(path.resolve()) if path.exists() else str(path)
        if key in seen:
            continue
        seen.add(key)
        if path.is_dir():
            # An SDF <include> names a model folder: its model.config and SDFs.
            todo += [p for p in sorted(path.iterdir()) if p.suffix in (".config", ".sdf")]
            digests[key] = "folder"
            continue
        if not path.is_file():
            digests[key] = "missing"
            continue
        digests[key] = _sha(path.read_bytes())
        if path.suffix.lower() in (".sdf", ".urdf", ".xml", ".xacro", ".config"):
            for reference in _references(path):
                target = _resolve(reference, path.parent, packages)
                if target is None:
                    digests[f"unresolved:{reference}"] = ""
                else:
                    todo.append(target)
    # Keys relative to the model's folder, so that a moved checkout keeps them.
    base = str(start.resolve().parent)
    return _sha(json.dumps(sorted((k.replace(base, "."), v) for k, v in digests.items())).encode())


@functools.lru_cache(maxsize=8)
def _cached_source_digest(module: str) -> str:
    return source_digest(module)


@functools.lru_cache(maxsize=64)
def cached_model_digest(model_file: str) -> str:
    """model_digest, once per process (a G1 URDF's meshes take ~0.13 s)."""
    return model_digest(model_file)


def run_key(scenario_text: str, model_file: str, module: str = SIMULATION_MODULE) -> str:
    """The key of one stored run: the resolved scenario (as canonical text),
    the model and what it references, the source of the module that runs it
    (the simulation's by default) and the versions."""
    text = json.dumps(
        [
            scenario_text,
            cached_model_digest(model_file),
            _cached_source_digest(module),
            versions(),
        ]
    )
    return _sha(text.encode())[:24]
