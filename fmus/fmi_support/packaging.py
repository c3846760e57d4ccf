"""Build a pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) co-simulation FMU, cached by content.

Both versions are built from the same packages and the same model slave class; the entry
module combines that class with the version's adapter (:mod:`.fmi2` or :mod:`.fmi3`). The
root package's name depends on the packages only, not on the version, so the FMI 2.0 and
FMI 3.0 FMUs of one model share one stable import copy and numba cache (``stable_cache``).

Layout of the FMU's resources (besides pythonfmu's own copy of itself)::

    <entry>.py              the slave module pythonfmu loads (name unique per content)
    <root>/                 root package, name unique per content (see stable_cache)
        fmi_support/        this package
        <package>/ ...      the model's packages, e.g. tracked_vehicle or powertrain
    python_host.txt         libpython and interpreter for hosts without Python
    build_hash.txt          content hash of everything above
    compiled_for.txt        what the shipped compiled kernels are for (see compiled.py)

With a ``warmup`` the kernels are compiled at build time and numba's cache files are packed
beside the sources (:mod:`.compiled`); they are not part of the content hash.

On Linux the binary the host loads is our shim (``native/shim.c`` for FMI 2.0,
``native/shim3.c`` for FMI 3.0, compiled here with the system C compiler) and pythonfmu's
unchanged binary sits beside it as ``<modelIdentifier>_pythonfmu.so``. An FMI 3.0 model
with terminals gets ``terminalsAndIcons/terminalsAndIcons.xml``. Without a C compiler the
FMU keeps pythonfmu's binary alone and a warning says what is lost.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import warnings
import zipfile
from collections.abc import Mapping
from pathlib import Path

from . import compiled

HERE = Path(__file__).resolve().parent
SHIM_SOURCE = HERE / "native" / "shim.c"
SHIM3_SOURCE = HERE / "native" / "shim3.c"
FMI_VERSIONS = (2, 3)
_SKIP_DIRS = {"__pycache__", ".pytest_cache"}
_log = logging.getLogger(__name__)
_SKIP_SUFFIXES = {".pyc", ".pyo", ".so", ".fmu", ".o"}


def _files(folder: Path) -> list[Path]:
    out = []
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder)
        if any(part in _SKIP_DIRS for part in rel.parts) or p.suffix in _SKIP_SUFFIXES:
            continue
        if p.is_file():
            out.append(p)
    return out


def content_hash(packages: Mapping[str, Path], extra: str = "") -> str:
    """SHA-256 (first 12 hex digits) of every source that goes into the FMU.

    Parameters
    ----------
    packages : mapping of str to pathlib.Path
        Package name inside the FMU -> its source folder.
    extra : str
        Anything else that changes the FMU (model identifier, class, options).
    """
    import pythonfmu

    h = hashlib.sha256()
    h.update(extra.encode())
    h.update(f"pythonfmu {pythonfmu.__version__} python {sys.version_info[:2]}".encode())
    h.update(_python_host_text().encode())
    for name, folder in sorted({**packages, "fmi_support": HERE}.items()):
        for f in _files(folder):
            h.update(f"{name}/{f.relative_to(folder).as_posix()}\0".encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _python_host_text() -> str:
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    soname = sysconfig.get_config_var("INSTSONAME") or ""
    libpython = Path(libdir) / soname if libdir and soname else None
    lines = [
        "# Python used by hosts that have none of their own (read by the native shim);",
        "# $TRACKED_COSIM_LIBPYTHON and $TRACKED_COSIM_PYTHON override these lines.",
        f"libpython={libpython if libpython and libpython.is_file() else ''}",
        f"python={sys.executable}",
    ]
    return "\n".join(lines) + "\n"


def built_hash(fmu: Path) -> str | None:
    """The content hash recorded in an FMU built here, or None."""
    try:
        with zipfile.ZipFile(fmu) as z:
            return z.read("resources/build_hash.txt").decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def compile_shim(out: Path, fmi_version: int = 2) -> bool:
    """Compile the native shim of ``fmi_version`` to ``out``; False if no C compiler works."""
    cc = os.environ.get("CC", "cc")
    if fmi_version == 3:
        import pythonfmu3

        headers = Path(pythonfmu3.__file__).parent / "pythonfmu-export" / "src" / "fmi"
        source, include = SHIM3_SOURCE, ["-I", str(headers), "-I", str(SHIM_SOURCE.parent)]
    else:
        source, include = SHIM_SOURCE, ["-I", str(SHIM_SOURCE.parent)]
    cmd = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", *include, "-o", str(out),
           str(source), "-ldl", "-lpthread"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return res.returncode == 0 and out.is_file()


def build_python_fmu(
    *,
    model_identifier: str,
    slave_module: str,
    slave_class: str,
    packages: Mapping[str, Path],
    out_dir: Path,
    data_files: Mapping[str, Path] | None = None,
    force: bool = False,
    fmi_version: int = 2,
    warmup: str | None = None,
) -> Path:
    """Build ``<out_dir>/<model_identifier>.fmu`` unless an identical one is there.

    Parameters
    ----------
    model_identifier : str
        FMI model identifier; also the class name of the slave in the FMU.
    slave_module : str
        Module of the slave class, relative to the root package
        (e.g. ``"tracked_vehicle.fmu.slave"``).
    slave_class : str
        Name of the :class:`~.slave.GuardedSlave` subclass in that module.
    packages : mapping of str to pathlib.Path
        Package name inside the FMU -> source folder (copied without caches).
    out_dir : pathlib.Path
        Folder for the FMU.
    data_files : mapping of str to pathlib.Path, optional
        Extra files for the resources folder: name inside resources -> source file.
    force : bool
        Rebuild even if the content hash matches.
    fmi_version : {2, 3}
        FMI 2.0 (pythonfmu) or FMI 3.0 (pythonfmu3) co-simulation.
    warmup : str, optional
        ``module:function`` (relative to the root package) that compiles the model's kernels;
        its numba cache files are shipped in the FMU. If it fails, the FMU is built without
        them and a warning says why.

    Returns
    -------
    pathlib.Path
        The FMU.
    """
    if fmi_version not in FMI_VERSIONS:
        raise ValueError(f"FMI version {fmi_version!r}: this builder writes 2 or 3")
    if fmi_version == 3:
        import pythonfmu3
        from pythonfmu3.builder import FmuBuilder

        tool = f":fmi3 pythonfmu3 {pythonfmu3.__version__}"
    else:
        from pythonfmu.builder import FmuBuilder

        tool = ""
    data_files = dict(data_files or {})
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{model_identifier}.fmu"
    extra = f"{model_identifier}:{slave_module}:{slave_class}:{warmup}:" + ",".join(
        f"{k}={hashlib.sha256(Path(v).read_bytes()).hexdigest()}" for k, v in
        sorted(data_files.items())
    )
    package_digest = content_hash(packages, extra)  # the same for both FMI versions
    digest = content_hash(packages, extra + tool)
    # two processes asking for the same FMU (two runs, sweep workers, parallel tests) build
    # it once: the second waits and then finds it built
    with _lock(out_dir / f".{model_identifier}.fmu.lock"):
        if not force and target.is_file() and built_hash(target) == digest:
            return target
        _build(target, model_identifier, packages, slave_module, slave_class, data_files,
               fmi_version, package_digest, digest, warmup, FmuBuilder)
    return target


def _lock(path: Path):
    """An exclusive lock across processes, held while the ``with`` block runs."""
    from filelock import FileLock  # build time only: the FMU itself never needs it

    return FileLock(path)


def _build(target: Path, model_identifier: str, packages: Mapping[str, Path],
           slave_module: str, slave_class: str, data_files: Mapping[str, Path],
           fmi_version: int, package_digest: str, digest: str, warmup: str | None,
           builder: type) -> None:
    """Stage the packages, compile the kernels, build and write ``target`` atomically."""
    out_dir = target.parent
    root = f"{model_identifier.lower()}_{package_digest}_pkg"
    entry = f"{model_identifier.lower()}_{digest}"
    with tempfile.TemporaryDirectory(prefix="fmubuild_") as tmp:
        tmp = Path(tmp)
        stage = tmp / "stage"
        pkg_root = stage / root
        pkg_root.mkdir(parents=True)
        # the root's content must follow from its name alone (the FMI 2.0 and 3.0 FMUs share
        # it): the package digest, not the version's build digest, goes into its text
        (pkg_root / "__init__.py").write_text(
            f'"""Packages of the {model_identifier} FMU, sources {package_digest}."""\n'
        )
        for name, folder in {**packages, "fmi_support": HERE}.items():
            for f in _files(Path(folder)):
                dest = pkg_root / name / f.relative_to(folder)
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(f, dest)
        extras = []
        for name, src in {"python_host.txt": None, "build_hash.txt": None, **data_files}.items():
            dest = stage / name
            if name == "python_host.txt":
                dest.write_text(_python_host_text())
            elif name == "build_hash.txt":
                dest.write_text(digest + "\n")
            else:
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest)
            extras.append(dest)
        # the FMI 2.0 and 3.0 FMUs of a model share the root package: if a load of one of
        # them already imported it (from the stable cache), the builder reuses it
        preloaded = root in sys.modules
        shipped = _compile_kernels(stage, pkg_root, root, warmup) if warmup else []
        if shipped:
            signature = stage / compiled.SIGNATURE_FILE
            signature.write_text(compiled.host_signature())
            extras.append(signature)
        script = stage / f"{entry}.py"
        script.write_text(_entry_source(model_identifier, root, slave_module, slave_class,
                                        fmi_version))

        built = builder.build_FMU(
            script, dest=tmp / "out", project_files=[pkg_root, *extras]
        )
        terminals = _terminals_xml(root, slave_module, slave_class, Path(built))
        # The builder imported the entry module and, unless it was loaded already, the root
        # package from the staging folder that is deleted below: forget both, or a later
        # load of this FMU in the same process would reuse modules whose files are gone. A
        # root loaded before stays: FMUs loaded from it hold its classes, and a second copy
        # of the package in the process would make its isinstance checks fail.
        for name in [m for m in sys.modules if m == entry or (not preloaded and (
                m == root or m.startswith(root + ".")))]:
            sys.modules.pop(name, None)
        for path in [p for p in sys.path if p.startswith(str(tmp))]:
            sys.path.remove(path)
        shim = tmp / "shim.so"
        have_shim = compile_shim(shim, fmi_version)
        if not have_shim:
            warnings.warn(
                "no C compiler: the FMU uses pythonfmu's binary alone (native hosts need "
                "LD_PRELOAD of libpython; errors are reported as fmi2Fatal/fmi2Discard and "
                "logged only with debug logging on)",
                stacklevel=2,
            )
        partial = out_dir / f".{model_identifier}.fmu.{os.getpid()}.partial"
        _rewrite(Path(built), partial, model_identifier, shim if have_shim else None,
                 {f"resources/{f.relative_to(stage).as_posix()}": f for f in shipped},
                 terminals)
        os.replace(partial, target)


def _terminals_xml(root: str, slave_module: str, slave_class: str, fmu: Path) -> bytes | None:
    """terminalsAndIcons.xml of an FMI 3.0 model that declares terminals, else None."""
    import importlib

    from .model_description3 import terminals_and_icons

    try:
        cls = getattr(importlib.import_module(f"{root}.{slave_module}"), slave_class)
    except (ImportError, AttributeError):
        return None
    terminals = getattr(cls, "TERMINALS", ())
    with zipfile.ZipFile(fmu) as z:
        if not terminals or b'fmiVersion="3.0"' not in z.read("modelDescription.xml"):
            return None
    variables = {s.name: "input" for s in cls.INPUTS}
    variables.update({s.name: "output" for s in cls.OUTPUTS})
    return terminals_and_icons(terminals, variables)


def _compile_kernels(stage: Path, pkg_root: Path, root: str, warmup: str) -> list[Path]:
    """Compile the kernels on the staged copy; returns the cache files to ship.

    Builds of the same sources into other folders (FMI 2.0 and 3.0, other out dirs) share
    the kept kernels: the lock makes a second build wait for the first's, then seed from it
    and compile nothing, instead of compiling the same code beside it. When the seed is the
    whole output of an earlier warm-up on this host (``compiled.seeded_whole``) the warm-up
    is not run again (it would only load every kernel: ~10 s of CPU for the vehicle).
    """
    shared = compiled.build_cache(root).parent
    try:
        shared.mkdir(parents=True, exist_ok=True)
    except OSError:  # a read-only home: nothing is kept, so nothing to share
        shared = stage
    with _lock(shared / f".{root}.lock"):
        compiled.seed(pkg_root)
        if compiled.seeded_whole(pkg_root):
            return compiled.cache_files(pkg_root)
        # the one long wait a first run has (the tracked vehicle: ~2.5 min on 2 cores):
        # say so, not a silent terminal (a host without logging set up shows warnings)
        _log.warning("%s: compiling the model's kernels to ship them in its FMU (first build "
                     "of these sources only; minutes: about 2.5 for the tracked vehicle on 2 "
                     "cores)", root.rsplit("_", 2)[0])
        failure = compiled.compile_staged(stage, root, warmup)
        if failure is not None:
            warnings.warn(f"kernels not compiled at build ({failure}): the FMU compiles them "
                          "at its first load", stacklevel=3)
            return []
        compiled.keep(pkg_root)
    return compiled.cache_files(pkg_root)


def _rewrite(src: Path, dest: Path, model_identifier: str, shim: Path | None,
             add: Mapping[str, Path] | None = None, terminals: bytes | None = None) -> None:
    """Copy the FMU, putting the shim in front of pythonfmu's Linux binary and adding the
    files ``add`` (name in the archive -> file) and an FMI 3.0 ``terminals`` document."""
    linux = {f"binaries/{d}/{model_identifier}.so" for d in ("linux64", "x86_64-linux")}
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename in linux and shim is not None:
                folder = item.filename.rsplit("/", 1)[0]
                zout.writestr(f"{folder}/{model_identifier}_pythonfmu.so", data)
                zout.write(shim, item.filename)
            else:
                zout.writestr(item, data)
        for name, path in (add or {}).items():
            zout.write(path, name)
        if terminals is not None:
            zout.writestr("terminalsAndIcons/terminalsAndIcons.xml", terminals)


def _entry_source(model_identifier: str, root: str, slave_module: str, slave_class: str,
                  fmi_version: int = 2) -> str:
    # executed at each instantiation (pythonfmu 0.7: import, then exec to find the class):
    # keep it to imports from the already loaded root package
    if fmi_version == 3:
        # pythonfmu3 finds the class by a regular expression that wants "Fmi3Slave" among
        # the bases, so it is named once more (already a base of the adapter)
        adapter = (f"from {root}.fmi_support.fmi3 import Fmi3Adapter as _Adapter\n"
                   "import pythonfmu3 as _pythonfmu3\n")
        bases, balance = "_Model, _Adapter, _pythonfmu3.Fmi3Slave", ""
    else:
        adapter = f"from {root}.fmi_support.fmi2 import Fmi2Adapter as _Adapter\n"
        bases = "_Model, _Adapter"
        balance = """
# pythonfmu 0.7's findClass executes this file in the module's globals and then releases
# the dict it only borrowed (Py_DECREF of PyModule_GetDict): one extra reference per
# execution keeps the module's namespace alive (it lives as long as the process anyway)
_ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))
"""
    return f'''"""pythonfmu entry of the {model_identifier} FMU, FMI {fmi_version}.0 (generated)."""

import ctypes as _ctypes
import importlib.util as _util
import sys as _sys
from pathlib import Path as _Path
{balance}
if "{root}" not in _sys.modules:
    _RES = _Path(__file__).resolve().parent
    _spec = _util.spec_from_file_location(
        "{root}_boot", _RES / "{root}" / "fmi_support" / "stable_cache.py"
    )
    _boot = _util.module_from_spec(_spec)
    _spec.loader.exec_module(_boot)
    _boot.import_root(_RES, "{root}")

from {root}.{slave_module} import {slave_class} as _Model
{adapter}

class {model_identifier}({bases}):
    """The {model_identifier} co-simulation slave."""
'''
