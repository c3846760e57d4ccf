"""Import an FMU's Python package from a stable, content-addressed folder.

An FMU is unpacked to a new temporary folder at each load, and numba keys its disk cache by
the source file's path and time stamp: imported from the unpacked folder, every kernel is
recompiled at every load. The FMU's packages therefore sit under one root package whose
name carries the hash of their content (``<model>_<hash>_pkg``); at the first load that
root is copied, once and atomically, to ``<cache>/<root>/`` and imported from there, so
the path is the same at every load and numba's cache is found again. Different contents
get different names, so two FMUs (or two versions of one) never collide in one process.

The cache folder is, in this order: ``$TRACKED_COSIM_FMU_CACHE``,
``$XDG_CACHE_HOME/tracked-cosim/fmu``, ``~/.cache/tracked-cosim/fmu``, and a folder in the
system's temporary directory. Python imports (and numba unpickles its cache) from there, so
a folder is used only when it is private: owned by this user, no symbolic link, mode 0700
(a folder of ours with a wider mode is narrowed; one owned by anyone else is refused). Before
each import the cached copy's files are compared, by SHA-256 over every source file, with
the FMU's own copy that the name's hash stands for; a copy that differs (tampered with, or
left half-written) is replaced. If no folder qualifies the package is imported from the
unpacked FMU (correct, only slower to start). Each load touches the copy's marker; copies
not loaded for two weeks are removed when a new one is installed.

Several processes share the cache (test workers, sweep workers, runs side by side), and a
process imports modules of its root package lazily, long after its first load. So a copy
appears only whole (staged in a temporary folder, then renamed), and is never removed while
a process uses it: each process holds a shared ``flock`` on ``.<root>.lock`` for as long as it
lives, and pruning or replacing a copy needs the exclusive lock without waiting for it (a
differing copy in use is left alone and the process imports from its own FMU instead).

This module is loaded by file path from the FMU's resources before any package of the FMU
is importable, so it uses only the standard library and no relative imports.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import shutil
import stat
import sys
import tempfile
import time
import uuid
import warnings
from pathlib import Path
from types import ModuleType

_MARKER = ".complete"
#: A copy not loaded for this long is removed when another FMU is installed [s].
PRUNE_AFTER = 14 * 24 * 3600.0
#: Longest wait for a shared lock while another process replaces or prunes a copy [s].
LOCK_WAIT = 30.0

try:
    import fcntl
except ImportError:  # no flock (Windows): copies are used but never replaced nor pruned
    fcntl = None
#: Stands for a shared lock where there is no flock.
_UNLOCKED = -1

# Lock files held (shared) for the life of the process: one per copy it imports from. A
# process may import a module of its root package at any time (lazily), so the copy must
# stay while the process lives; pruning and replacing need the exclusive lock.
_HELD: dict[str, int] = {}


def cache_roots() -> list[Path]:
    """Candidate cache folders, most preferred first."""
    roots = []
    env = os.environ.get("TRACKED_COSIM_FMU_CACHE")
    if env:
        roots.append(Path(env))
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        roots.append(Path(xdg) / "tracked-cosim" / "fmu")
    try:
        roots.append(Path.home() / ".cache" / "tracked-cosim" / "fmu")
    except RuntimeError:  # no home directory
        pass
    uid = getattr(os, "getuid", lambda: "user")()
    roots.append(Path(tempfile.gettempdir()) / f"tracked-cosim-{uid}-fmu")  # one level: checked
    return roots


def _lock_file(cache: Path, root_name: str) -> Path:
    return cache / f".{root_name}.lock"


def _lock(path: Path, exclusive: bool, wait: float) -> int | None:
    """Open ``path`` and lock it (``flock``); the descriptor, or None if not locked in ``wait``
    seconds.

    A lock file removed by a pruner between our open and our lock is stale (a newcomer
    opens a new file): the lock is taken again on the file the path names now.
    """
    if fcntl is None:
        return None if exclusive else _UNLOCKED
    mode = fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH
    deadline = time.monotonic() + wait
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(fd, mode | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.02)
            continue
        try:
            current = os.path.samestat(os.fstat(fd), os.stat(path))
        except OSError:
            current = False
        if current:
            return fd
        os.close(fd)


def _upgrade(fd: int) -> bool:
    """Make our shared lock exclusive if no other process holds the file (never waits)."""
    if fd == _UNLOCKED:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    return True


def _release(fd: int) -> None:
    if fd != _UNLOCKED:
        os.close(fd)


def _remove(folder: Path) -> None:
    """Remove ``folder``: renamed away first (atomic), so no half-removed copy has its name."""
    trash = folder.with_name(f".{folder.name}.removed.{uuid.uuid4().hex}")
    os.replace(folder, trash)
    shutil.rmtree(trash, ignore_errors=True)


def _prune(cache: Path, keep: str) -> None:
    """Remove copies not loaded for PRUNE_AFTER (each load touches the marker) that no live
    process uses (one that does holds the copy's lock), and leftovers of interrupted
    installs as old."""
    now = time.time()
    for marker in cache.glob(f"*_pkg/{_MARKER}"):
        root = marker.parent
        try:
            if root.name == keep or now - marker.stat().st_mtime <= PRUNE_AFTER:
                continue
        except OSError:
            continue
        lock_path = _lock_file(cache, root.name)
        fd = _lock(lock_path, exclusive=True, wait=0.0)
        if fd is None:
            continue  # in use
        try:
            if now - marker.stat().st_mtime > PRUNE_AFTER:  # not loaded meanwhile
                _remove(root)
                os.unlink(lock_path)
        except OSError:
            pass
        finally:
            os.close(fd)
    for left in cache.glob(".*_pkg.*"):
        try:
            if left.is_dir() and now - left.stat().st_mtime > PRUNE_AFTER:
                shutil.rmtree(left, ignore_errors=True)
        except OSError:
            pass


# Generated next to the sources (bytecode, numba's cache): not part of the content.
_GENERATED_DIRS = ("__pycache__",)
_GENERATED_SUFFIXES = (".pyc", ".nbi", ".nbc")


def tree_digest(folder: Path) -> str:
    """SHA-256 over the relative names and bytes of every source file under ``folder``.

    Generated folders are not entered: other processes write numba's cache there while
    this one reads.
    """
    entries = []
    for dirpath, dirnames, filenames in os.walk(folder):
        dirnames[:] = [d for d in dirnames if d not in _GENERATED_DIRS]
        here = Path(dirpath)
        for name in dirnames:
            if (here / name).is_symlink():
                entries.append(here / name)  # not followed by os.walk: hashed as a link
        entries += [here / n for n in filenames
                    if n != _MARKER and not n.endswith(_GENERATED_SUFFIXES)]
    h = hashlib.sha256()
    for path in sorted(entries, key=lambda p: p.relative_to(folder).as_posix()):
        h.update(path.relative_to(folder).as_posix().encode() + b"\0")
        h.update(b"<link>" if path.is_symlink() else path.read_bytes())
    return h.hexdigest()


def private_folder(folder: Path) -> bool:
    """Make ``folder`` (mode 0700) if missing; True if it is ours alone to import from.

    Refused: a symbolic link, or a folder owned by another user. A folder of ours with a
    wider mode is narrowed to 0700.
    """
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = os.lstat(folder)
        if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
            return False
        if hasattr(os, "getuid"):
            if info.st_uid != os.getuid():
                return False
            if info.st_mode & 0o077:
                os.chmod(folder, 0o700)
    except OSError:
        return False
    return True


def _install(source: Path, root_name: str, cache: Path) -> Path | None:
    """Copy ``source/root_name`` into ``cache`` once; return the folder to put on sys.path.

    The copy is used only if its content equals the FMU's own (``tree_digest``), and it is
    kept for the life of the process (a shared lock; see ``_HELD``). None: import from the
    FMU itself.
    """
    if not private_folder(cache):
        warnings.warn(f"FMU code cache {cache} is not a private folder of this user (mode "
                      "0700): not used", stacklevel=2)
        return None
    lock_path = _lock_file(cache, root_name)
    fd = _HELD.pop(str(lock_path), None)
    if fd is None:
        try:
            fd = _lock(lock_path, exclusive=False, wait=LOCK_WAIT)
        except OSError:
            fd = None
    if fd is None:
        return None
    try:
        installed = _use_or_install(source / root_name, cache / root_name, fd)
    except OSError:
        installed = None
    if installed is None:
        _release(fd)
        return None
    _HELD[str(lock_path)] = fd
    if installed:
        try:
            _prune(cache, root_name)
        except OSError:
            pass
    return cache


def _use_or_install(source: Path, target: Path, fd: int) -> bool | None:
    """With the shared lock ``fd`` on ``target``: True if installed now, False if a good copy
    was there already, None if it cannot be used (a differing copy another process uses)."""
    want = tree_digest(source)
    if (target / _MARKER).is_file() and tree_digest(target) == want:
        os.utime(target / _MARKER)  # loaded: not to be pruned
        return False
    if target.exists():
        # differs from the FMU it claims to be (tampered with): replace it, unless another
        # process imports from it now; then leave it and import from the FMU
        if not _upgrade(fd):
            return None
        _remove(target)
    staging = target.with_name(f".{target.name}.{uuid.uuid4().hex}")
    try:
        shutil.copytree(source, staging / target.name)
        (staging / target.name / _MARKER).write_text(target.name)
        try:
            os.replace(staging / target.name, target)  # atomic; fails if another won the race
        except OSError:
            pass
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    if fd != _UNLOCKED:
        fcntl.flock(fd, fcntl.LOCK_SH)  # back to shared if it was made exclusive
    if (target / _MARKER).is_file() and tree_digest(target) == want:
        os.utime(target / _MARKER)
        return True
    return None


def import_root(resources: Path, root_name: str) -> ModuleType:
    """Import the FMU's root package from the stable cache (or from ``resources``).

    Parameters
    ----------
    resources : pathlib.Path
        The unpacked FMU's resources folder, which holds ``root_name/``.
    root_name : str
        Name of the root package, unique per content.

    Returns
    -------
    module
        The imported root package.
    """
    if root_name in sys.modules:
        return sys.modules[root_name]
    folder: Path | None = None
    for cache in cache_roots():
        folder = _install(resources, root_name, cache)
        if folder is not None:
            break
    folder = folder or resources
    # first on the path: an unpacked resources folder (deleted at unload) must not win
    if str(folder) in sys.path:
        sys.path.remove(str(folder))
    sys.path.insert(0, str(folder))
    return importlib.import_module(root_name)
