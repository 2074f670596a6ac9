"""Build FMI 2.0 co-simulation FMUs from kneecosim units, cached by content hash.

Each FMU carries, under ``resources/``:
- ``kneecosim_<unit>_<hash>.py``: the generated pythonfmu script (its module name is the
  script name, so it is unique per unit, structure and source version);
- ``kcs_<hash>/``: a private copy of ``units/`` and of ``fmus/slave.py``, imported only
  through that package name, so two FMUs built from different sources never share modules
  in one interpreter (pythonfmu 0.7 FMUs share the host's interpreter, as measured);
- ``requirements.txt``: what ``pythonfmu deploy`` installs into the host Python.

The hash covers every source file copied, the unit name, the structure and the versions of
pythonfmu and Python, so an FMU in the cache is reused exactly when it would be rebuilt
identical.
"""
from __future__ import annotations

import hashlib
import inspect
import importlib.metadata
import json
import os
import pickle
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Any

from pythonfmu.builder import FmuBuilder

from units import registry
from units.cache import user_cache
from units.quantities import UNITS, lookup

_REPO_UNITS = Path(registry.__file__).resolve().parent
_SLAVE = Path(__file__).resolve().parent / "slave.py"
#: what each unit package imports beyond the standard library (the FMU's requirements.txt)
_REQUIREMENTS = {"knee": ("numpy", "scipy", "trimesh", "numba"),
                 "musculoskeletal": ("numpy", "scipy", "daqp")}


def cache_dir() -> Path:
    """Where built FMUs are kept: ``fmus`` in the user cache (units.cache)."""
    return user_cache("fmus")


def _sources(unit: str) -> list[Path]:
    """The files an FMU of ``unit`` carries: the contract and the unit's own subpackage
    (a PID FMU does not carry, nor get rebuilt for, the knee)."""
    package = registry.get(unit).__module__.split(".")[1]
    # contract.py and what it imports (a declaration's citation keys are checked against
    # references.bib, which citations.py reads)
    common = [_REPO_UNITS / n for n in ("__init__.py", "contract.py", "errors.py",
                                        "quantities.py", "citations.py", "references.bib",
                                        "cache.py")]
    own = sorted(p for p in (_REPO_UNITS / package).rglob("*")
                 if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc")
    return [*common, *own, _SLAVE]


def content_hash(unit: str, structure: dict[str, Any] | None = None,
                 resolved: dict[str, Any] | None = None) -> str:
    digest = hashlib.sha256()
    if resolved is not None:
        digest.update(hashlib.sha256(_pickled(resolved)).digest())
    for path in _sources(unit):
        digest.update(path.relative_to(_REPO_UNITS.parent).as_posix().encode())
        digest.update(path.read_bytes())
    digest.update(json.dumps([unit, structure or {}], sort_keys=True).encode())
    digest.update(importlib.metadata.version("pythonfmu").encode())
    digest.update(f"{sys.version_info.major}.{sys.version_info.minor}".encode())
    return digest.hexdigest()[:12]


def build_fmu(unit: str, structure: dict[str, Any] | None = None,
              directory: Path | str | None = None, force: bool = False,
              resolved: dict[str, Any] | None = None) -> Path:
    """The FMU of registered unit ``unit`` with ``structure``, built if not yet cached.

    ``resolved``: the structure with its file-naming options already read
    (``orchestrator.structure``); the FMU then carries it as ``resources/structure.pkl``
    (builtins and numpy only) and needs no file but its own. With ``directory`` the FMU is
    written there (named ``<unit>.fmu``) and the cache is only used as its source when it
    already holds the same hash.
    """
    structure = dict(structure or {})
    unit_class = registry.get(unit)
    unit_class.declare(**(resolved or structure))  # fail here, not inside pythonfmu
    digest = content_hash(unit, structure, resolved)
    cached = cache_dir() / digest / f"{unit}.fmu"
    if force or not cached.exists() or _fmu_hash(cached) != digest:
        cached.parent.mkdir(parents=True, exist_ok=True)
        _build(unit, unit_class, structure, digest, cached, resolved)
    if directory is None:
        return cached
    target = Path(directory) / (f"{unit}.fmu" if not structure else f"{unit}_{digest[:6]}.fmu")
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(cached, target)
    return target


def _fmu_hash(path: Path) -> str | None:
    try:
        with zipfile.ZipFile(path) as z:
            return json.loads(z.read("resources/kneecosim.json"))["hash"]
    except (OSError, KeyError, zipfile.BadZipFile, ValueError):
        return None


def _unit_table(unit_class: type, structure: dict[str, Any]) -> dict[str, Any]:
    declaration = unit_class.declare(**structure)
    names = {p.unit for p in (*declaration.parameters, *declaration.inputs, *declaration.outputs)}
    table = {}
    for name in sorted(names - {"1"}):
        d = lookup(name)
        display = UNITS[name].display if name in UNITS else ()
        table[name] = (d.exponents, d.factor, d.offset, display)
    return table


def _pickled(value: Any) -> bytes:
    return pickle.dumps(value, protocol=4)


def _script(unit: str, unit_class: type, structure: dict[str, Any], digest: str,
            resolved: dict[str, Any] | None) -> str:
    package = f"kcs_{digest}"
    module = unit_class.__module__
    table = _unit_table(unit_class, resolved or structure)
    version = _version()
    if resolved is None:
        head, value = "", repr(structure)
    else:
        head = "import pathlib\nimport pickle\n"
        value = 'pickle.loads((pathlib.Path(__file__).parent / "structure.pkl").read_bytes())'
    return (
        f'"""FMU script for kneecosim unit \'{unit}\' (generated, content hash {digest})."""\n'
        f"{head}"
        f"from {package}.slave import UnitSlave, keep_module_alive\n"
        f"from {package}.{module} import {unit_class.__name__} as _Unit\n\n"
        f"keep_module_alive(globals())\n\n\n"
        f"class kneecosim_{unit}(UnitSlave):\n"
        f"    unit_class = _Unit\n"
        f"    structure = {value}\n"
        f"    unit_definitions = {table!r}\n"
        f"    kneecosim_version = {version!r}\n"
    )


def _version() -> str:
    try:
        return importlib.metadata.version("kneecosim")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


def _build(unit: str, unit_class: type, structure: dict[str, Any], digest: str,
           target: Path, resolved: dict[str, Any] | None = None) -> None:
    script_name = f"kneecosim_{unit}_{digest}"
    package = f"kcs_{digest}"
    saved_path, saved_modules = list(sys.path), set(sys.modules)
    with tempfile.TemporaryDirectory(prefix="kneecosim_build_") as tmp:
        stage = Path(tmp)
        pkg = stage / package
        for path in _sources(unit)[:-1]:
            copy = pkg / "units" / path.relative_to(_REPO_UNITS)
            copy.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, copy)
        shutil.copyfile(_SLAVE, pkg / "slave.py")
        (pkg / "__init__.py").write_text(f'"""Private copy of kneecosim units ({digest})."""\n')
        own = registry.get(unit).__module__.split(".")[1]
        (stage / "requirements.txt").write_text("\n".join(_requirements(own)) + "\n")
        (stage / "kneecosim.json").write_text(json.dumps(
            {"hash": digest, "unit": unit, "structure": structure, "version": _version()}))
        script = stage / f"{script_name}.py"
        script.write_text(_script(unit, unit_class, structure, digest, resolved))
        extra = []
        if resolved is not None:
            (stage / "structure.pkl").write_bytes(_pickled(resolved))
            extra.append(stage / "structure.pkl")
        out = stage / "out"
        try:
            built = FmuBuilder.build_FMU(
                script, dest=out,
                project_files=[pkg, stage / "requirements.txt", stage / "kneecosim.json",
                               *extra],
                canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        finally:
            # pythonfmu imports the script into this process to read its variables; drop it
            # so the FMU, once loaded, imports its own resources copy.
            sys.path[:] = saved_path
            for name in set(sys.modules) - saved_modules:
                if name.startswith((script_name, package)):
                    del sys.modules[name]
        with zipfile.ZipFile(built) as z:
            if not any(n.startswith("binaries/") for n in z.namelist()):
                raise RuntimeError(
                    f"pythonfmu at {inspect.getfile(FmuBuilder)} built {unit} without binaries: it "
                    "is not the installed pythonfmu (an FMU's private copy was imported first)")
        partial = target.with_suffix(f".{os.getpid()}.part")
        shutil.copyfile(built, partial)
        os.replace(partial, target)  # atomic: parallel builders never see half a file


def _requirements(package: str) -> list[str]:
    lines = []
    for name in _REQUIREMENTS.get(package, ("numpy",)):
        try:
            lines.append(f"{name}>={importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            lines.append(name)
    return lines
