"""Kernels kept between FMU builds (``fmus.fmi_support.compiled``): a build whose seed is the
whole output of an earlier warm-up of the same sources on this host runs no warm-up; any file
missing, or another host's kernels, and it runs it again."""

from __future__ import annotations

from pathlib import Path

import pytest

from fmus.fmi_support import compiled, packaging

ROOT = "model_0123456789ab_pkg"
CACHE_FILES = ("kern/__pycache__/kern.f-3.py311.nbi", "kern/__pycache__/kern.f-3.py311.1.nbc")


def _stage(folder: Path, with_cache: bool) -> Path:
    """A staged root package with one source module and, if asked, numba's files beside it."""
    pkg_root = folder / "stage" / ROOT
    (pkg_root / "kern").mkdir(parents=True, exist_ok=True)
    (pkg_root / "kern" / "kern.py").write_text("def f(x):\n    return x\n")
    for name in CACHE_FILES if with_cache else ():
        (pkg_root / name).parent.mkdir(exist_ok=True)
        (pkg_root / name).write_bytes(name.encode())
    return pkg_root


@pytest.fixture()
def build_cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("TRACKED_COSIM_BUILD_CACHE", str(tmp_path / "kept"))
    return tmp_path / "kept" / ROOT


@pytest.fixture()
def warmups(monkeypatch) -> list[str]:
    """Records each warm-up the build starts; it writes numba's files as a real one would."""
    calls: list[str] = []

    def fake(stage: Path, root: str, warmup: str) -> None:
        calls.append(warmup)
        _stage(stage.parent, with_cache=True)

    monkeypatch.setattr(compiled, "compile_staged", fake)
    return calls


def test_a_build_seeded_with_a_whole_warmup_runs_none(tmp_path, build_cache, warmups):
    first = _stage(tmp_path / "a", with_cache=True)
    packaging._compile_kernels(first.parent, first, ROOT, "kern.kern:f")
    assert warmups == ["kern.kern:f"]  # nothing kept yet: the warm-up runs, then is kept
    assert sorted(p.relative_to(build_cache).as_posix()
                  for p in compiled.cache_files(build_cache)) == sorted(CACHE_FILES)

    second = _stage(tmp_path / "b", with_cache=False)
    shipped = packaging._compile_kernels(second.parent, second, ROOT, "kern.kern:f")
    assert warmups == ["kern.kern:f"]  # seeded whole: no second warm-up
    assert sorted(p.relative_to(second).as_posix() for p in shipped) == sorted(CACHE_FILES)
    assert [(second / n).read_bytes() for n in CACHE_FILES] == [n.encode() for n in CACHE_FILES]


def test_a_missing_kept_file_or_another_host_runs_the_warmup_again(tmp_path, build_cache,
                                                                   warmups):
    first = _stage(tmp_path / "a", with_cache=True)
    packaging._compile_kernels(first.parent, first, ROOT, "kern.kern:f")
    (build_cache / CACHE_FILES[1]).unlink()
    second = _stage(tmp_path / "b", with_cache=False)
    packaging._compile_kernels(second.parent, second, ROOT, "kern.kern:f")
    assert len(warmups) == 2

    manifest = build_cache / compiled.KEPT_FILE
    manifest.write_text(manifest.read_text().replace("cpu=", "cpu=another-"))
    compiled.seed(third := _stage(tmp_path / "c", with_cache=False))
    assert all((third / n).is_file() for n in CACHE_FILES)
    assert not compiled.seeded_whole(third)


def test_nothing_kept_is_never_whole(tmp_path, build_cache):
    pkg_root = _stage(tmp_path / "a", with_cache=False)
    assert compiled.keep(pkg_root) == 0
    assert not compiled.seeded_whole(pkg_root)


def test_a_build_that_compiles_says_so_and_a_seeded_one_is_quiet(tmp_path, build_cache,
                                                                 warmups, caplog):
    """The warm-up is a first run's one long wait: the command line names it."""
    caplog.set_level("WARNING", logger="fmus.fmi_support.packaging")
    first = _stage(tmp_path / "a", with_cache=True)
    packaging._compile_kernels(first.parent, first, ROOT, "kern.kern:f")
    said = [r.getMessage() for r in caplog.records]
    assert len(said) == 1 and said[0].startswith("model: compiling the model's kernels")
    assert "first build of these sources only" in said[0]
    caplog.clear()
    second = _stage(tmp_path / "b", with_cache=False)
    packaging._compile_kernels(second.parent, second, ROOT, "kern.kern:f")
    assert not caplog.records
