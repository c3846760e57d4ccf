"""The FMU code cache imports only from a private folder, and only a copy equal to the FMU's.

Uses ``import_root`` directly on a tiny root package in a fake FMU resources folder: a
tampered cached copy (one that writes a marker when imported) is replaced before anything
is imported from it; a cache folder that is a symbolic link or belongs to another user is
not used; one of ours with a wide mode is narrowed to 0700. With several processes on one
cache, a copy a live process uses is neither replaced nor pruned.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from fmus.fmi_support import stable_cache


def _resources(tmp_path: Path) -> tuple[Path, str]:
    root = f"probe_{uuid.uuid4().hex[:12]}_pkg"
    pkg = tmp_path / "resources" / root
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("VALUE = 'from the FMU'\n")
    return tmp_path / "resources", root


def _load(resources: Path, root: str, cache: Path, monkeypatch) -> object:
    monkeypatch.setattr(stable_cache, "cache_roots", lambda: [cache])
    sys.modules.pop(root, None)
    try:
        return stable_cache.import_root(resources, root)
    finally:
        sys.modules.pop(root, None)
        for entry in (str(cache), str(resources)):
            while entry in sys.path:
                sys.path.remove(entry)


def test_a_tampered_cached_copy_is_replaced_before_import(tmp_path, monkeypatch):
    resources, root = _resources(tmp_path)
    cache = tmp_path / "cache"
    module = _load(resources, root, cache, monkeypatch)
    assert module.VALUE == "from the FMU" and module.__file__.startswith(str(cache))
    assert stat.S_IMODE(os.stat(cache).st_mode) == 0o700
    marker = tmp_path / "marker"
    (cache / root / "__init__.py").write_text(
        f"open({str(marker)!r}, 'w').write('ran')\nVALUE = 'tampered'\n")
    again = _load(resources, root, cache, monkeypatch)
    assert again.VALUE == "from the FMU" and not marker.exists()
    assert (cache / root / "__init__.py").read_text() == "VALUE = 'from the FMU'\n"


def test_a_symlinked_cache_folder_is_not_used(tmp_path, monkeypatch):
    resources, root = _resources(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir(mode=0o700)
    link = tmp_path / "cache"
    link.symlink_to(elsewhere)
    with pytest.warns(UserWarning, match="not a private folder"):
        module = _load(resources, root, link, monkeypatch)
    assert module.__file__.startswith(str(resources))  # imported from the FMU itself
    assert not any(elsewhere.iterdir())


def test_a_wide_folder_of_ours_is_narrowed(tmp_path):
    folder = tmp_path / "wide"
    folder.mkdir()
    os.chmod(folder, 0o777)
    assert stable_cache.private_folder(folder)
    assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700


@pytest.mark.skipif(not hasattr(os, "getuid") or os.getuid() != 0,
                    reason="giving a folder to another user needs root")
def test_a_folder_owned_by_another_user_is_refused(tmp_path):
    folder = tmp_path / "theirs"
    folder.mkdir(mode=0o700)
    os.chown(folder, 65534, 65534)
    assert not stable_cache.private_folder(folder)


# -- several processes on one cache ------------------------------------------------------------
# A process imports modules of its FMU's root package lazily, long after its first load (the
# vehicle FMU imports fmi_support.model_description3 when a host asks for the description), so
# a copy must stay whole for as long as any process that loaded it lives.

_CHILD = """
import importlib, importlib.util, os, sys, time
from pathlib import Path
boot, resources, root, n, release = sys.argv[1:6]
spec = importlib.util.spec_from_file_location("boot", boot)
cache = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cache)
pkg = cache.import_root(Path(resources), root)
Path(release + ".loaded").write_text(pkg.__file__)
for i in range(int(n)):
    importlib.import_module(f"{root}.m{i}")  # lazily, as an FMU does
    time.sleep(0.05)
deadline = time.monotonic() + 60
while not os.path.exists(release) and time.monotonic() < deadline:
    time.sleep(0.02)
print(pkg.SIDE, pkg.__file__)
"""


def _package(tmp_path: Path, name: str, root: str, side: str, modules: int) -> Path:
    """A fake FMU resources folder holding ``root`` with ``modules`` submodules."""
    pkg = tmp_path / name / root
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(f"SIDE = {side!r}\n")
    for i in range(modules):
        (pkg / f"m{i}.py").write_text(f"I = {i}\n")
    return tmp_path / name


def _start(tmp_path: Path, cache: Path, resources: Path, root: str, modules: int,
           tag: str) -> tuple[subprocess.Popen, Path]:
    """A process that loads ``root``, imports its submodules lazily, and waits for its release
    file before it exits."""
    home = tmp_path / "home"  # a child that cannot use ``cache`` must not use the user's own
    env = dict(os.environ, TRACKED_COSIM_FMU_CACHE=str(cache), HOME=str(home),
               XDG_CACHE_HOME=str(home / "xdg"), TMPDIR=str(home))
    home.mkdir(exist_ok=True)
    release = tmp_path / f"release-{tag}"
    proc = subprocess.Popen(
        [sys.executable, "-c", _CHILD, stable_cache.__file__, str(resources), root,
         str(modules), str(release)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, release


def _wait_loaded(proc: subprocess.Popen, release: Path) -> None:
    deadline = time.monotonic() + 60
    while not release.with_name(release.name + ".loaded").exists():
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "the child did not load its package"
        time.sleep(0.02)


def _finish(proc: subprocess.Popen, release: Path) -> str:
    release.write_text("")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    return out


def test_a_copy_in_use_is_left_alone_by_a_process_that_finds_it_differs(tmp_path):
    """The race seen in two test workers: an FMU whose copy of the shared root differed
    replaced the copy while another process still imported modules from it."""
    root = f"probe_{uuid.uuid4().hex[:12]}_pkg"
    cache = tmp_path / "cache"
    user = _package(tmp_path, "a", root, "A", modules=20)
    other = _package(tmp_path, "b", root, "B", modules=0)  # same name, other content
    proc, release = _start(tmp_path, cache, user, root, 20, "a")
    _wait_loaded(proc, release)
    second, second_release = _start(tmp_path, cache, other, root, 0, "b")
    side_b = _finish(second, second_release).split()[0]
    # the other process loaded its own content (from its FMU) and left the copy in use
    assert side_b == "B"
    assert (cache / root / "__init__.py").read_text() == "SIDE = 'A'\n"
    side_a, file_a = _finish(proc, release).split()
    assert side_a == "A" and file_a.startswith(str(cache))  # every lazy import found its file


def test_processes_loading_one_root_at_once_share_one_whole_copy(tmp_path):
    root = f"probe_{uuid.uuid4().hex[:12]}_pkg"
    cache = tmp_path / "cache"
    resources = _package(tmp_path, "a", root, "A", modules=5)
    started = [_start(tmp_path, cache, resources, root, 5, f"p{i}") for i in range(4)]
    for proc, release in started:
        side, file = _finish(proc, release).split()
        assert side == "A" and file.startswith(str(cache))
    assert sorted(p.name for p in cache.iterdir() if not p.name.endswith(".lock")) == [root]


def test_pruning_keeps_a_copy_a_live_process_uses_and_removes_it_after(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    old = f"probe_{uuid.uuid4().hex[:12]}_pkg"
    proc, release = _start(tmp_path, cache, _package(tmp_path, "old", old, "old", 20), old,
                           20, "old")
    _wait_loaded(proc, release)
    aged = time.time() - stable_cache.PRUNE_AFTER - 3600.0
    os.utime(cache / old / ".complete", (aged, aged))  # not loaded for two weeks, yet in use
    newer, newer_root = _resources(tmp_path / "newer")
    _load(newer, newer_root, cache, monkeypatch)  # installs a new copy: prunes
    assert (cache / old / "__init__.py").is_file()
    assert _finish(proc, release).split()[0] == "old"  # its lazy imports found their files
    newest, newest_root = _resources(tmp_path / "newest")
    _load(newest, newest_root, cache, monkeypatch)  # the old copy's user is gone now
    assert not (cache / old).exists()
    assert (cache / newer_root).is_dir() and (cache / newest_root).is_dir()
