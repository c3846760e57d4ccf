"""Building FMUs: content-hash cache, unique module names per FMU, stable import cache."""

from __future__ import annotations

import os
import shutil
import threading
import time
import zipfile
from pathlib import Path

import pytest

from fmus.fmi_support import packaging
from fmus.fmi_support.packaging import build_python_fmu, built_hash

from .conftest import HERE, FmuCase, run_driver


def _build(src: Path, out: Path) -> Path:
    return build_python_fmu(model_identifier="Probe", slave_module="probe.slave",
                            slave_class="ProbeSlave", packages={"probe": src}, out_dir=out)


def test_unchanged_sources_are_not_rebuilt_changed_ones_are(tmp_path: Path) -> None:
    src = tmp_path / "probe"
    shutil.copytree(HERE / "probe", src, ignore=shutil.ignore_patterns("__pycache__"))
    fmu = _build(src, tmp_path / "out")
    first = (built_hash(fmu), fmu.stat().st_mtime_ns)
    os.utime(fmu, ns=(first[1] - 10**9, first[1] - 10**9))  # mark the file
    again = _build(src, tmp_path / "out")
    assert again == fmu and again.stat().st_mtime_ns == first[1] - 10**9  # not rewritten
    slave = src / "slave.py"
    slave.write_text(slave.read_text().replace('"mass", "Real", 2.0', '"mass", "Real", 3.0'))
    rebuilt = _build(src, tmp_path / "out")
    assert built_hash(rebuilt) != first[0]


def test_two_builds_of_one_fmu_at_once_build_it_once(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """Two runs or sweep workers asking for the same FMU at once: the second waits for the
    first and takes its FMU (without the lock both would stage, compile and write it)."""
    src = tmp_path / "probe"
    shutil.copytree(HERE / "probe", src, ignore=shutil.ignore_patterns("__pycache__"))
    builds = []
    real = packaging._build

    def slow_build(*args, **kwargs):
        builds.append(threading.get_ident())
        time.sleep(0.5)  # both callers are inside build_python_fmu by now
        real(*args, **kwargs)

    monkeypatch.setattr(packaging, "_build", slow_build)
    got = []
    threads = [threading.Thread(target=lambda: got.append(_build(src, tmp_path / "out")))
               for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert len(got) == 2 and got[0] == got[1] and got[0].is_file()
    assert len(builds) == 1, f"built {len(builds)} times"


def test_module_and_package_names_are_unique_per_content(tmp_path: Path,
                                                         probe_case: FmuCase) -> None:
    with zipfile.ZipFile(probe_case.fmu) as z:
        module = z.read("resources/slavemodule.txt").decode().strip()
        digest = z.read("resources/build_hash.txt").decode().strip()
        names = z.namelist()
    assert module == f"probe_{digest}"
    assert f"resources/probe_{digest}_pkg/fmi_support/guard.py" in names
    assert "binaries/linux64/Probe.so" in names and "binaries/linux64/Probe_pythonfmu.so" in names


def test_two_versions_of_one_fmu_in_one_process_do_not_collide(
        tmp_path: Path, probe_case: FmuCase, fmu_env: dict) -> None:
    # same model identifier and module layout, different content (mass 2 kg vs 8 kg): with
    # pythonfmu's fixed module names the second would silently run the first's code
    src = tmp_path / "probe"
    shutil.copytree(HERE / "probe", src, ignore=shutil.ignore_patterns("__pycache__"))
    slave = src / "slave.py"
    slave.write_text(slave.read_text().replace('"mass", "Real", 2.0', '"mass", "Real", 8.0'))
    heavy = _build(src, tmp_path / "heavy")
    r = run_driver(fmu_env, "pair", probe_case.args(fmu_b=str(heavy), n=20))
    alone_light = run_driver(fmu_env, "run", probe_case.args(n=20))["rows"][1:]
    alone_heavy = run_driver(fmu_env, "run", probe_case.args(fmu=str(heavy), n=20))["rows"][1:]
    assert r["a"] == alone_light and r["b"] == alone_heavy
    assert r["a"] != r["b"]


def test_second_load_imports_from_the_stable_cache(tmp_path: Path, probe_case: FmuCase) -> None:
    env = dict(os.environ, TRACKED_COSIM_FMU_CACHE=str(tmp_path / "cache"))
    run_driver(env, "startup", probe_case.args())
    with zipfile.ZipFile(probe_case.fmu) as z:
        digest = z.read("resources/build_hash.txt").decode().strip()
    root = tmp_path / "cache" / f"probe_{digest}_pkg"
    assert (root / ".complete").is_file()
    # numba wrote its cache beside the stable copy, so the next load finds it
    assert list((root / "probe" / "__pycache__").glob("*.nbi"))


def test_the_fmi2_and_fmi3_fmus_of_a_model_hold_the_same_root_package(
        probe_case: FmuCase, probe3_case: FmuCase) -> None:
    """They share one copy in the code cache by name, so their content must be the same: a
    differing one made every load of the other version replace the copy (and numba's cache
    beside it), under the feet of processes still importing from it."""
    def root_files(fmu: Path) -> dict[str, bytes]:
        with zipfile.ZipFile(fmu) as z:
            return {n.split("/", 1)[1]: z.read(n) for n in z.namelist()
                    if n.startswith("resources/") and n.split("/")[1].endswith("_pkg")
                    and not n.endswith("/") and "__pycache__" not in n}

    two, three = root_files(probe_case.fmu), root_files(probe3_case.fmu)
    assert two and two == three
