"""Packaging: the core install imports no extra, extras fail with one clear error,
the robot model and the scenarios are package data, pyproject lists it all."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

import apf_mujoco
from apf_mujoco.extras import EXTRAS, MissingExtraError, require

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(apf_mujoco.__file__).resolve().parent

#: Top-level modules of the extras and of what the core no longer needs.
NOT_CORE = (
    "matplotlib",
    "imageio_ffmpeg",
    "ompl",
    "extremitypathfinder",
    "scipy",
    "gymnasium",
    "ray",
)
#: Exactly what planning and simulation need (distribution names).
CORE = {"mujoco", "numpy", "numba", "shapely", "pyyaml", "tqdm", "imageio", "pillow"}

# Imports `modules` in a fresh interpreter where the NOT_CORE modules cannot be
# imported (as in a core install), and prints which of them our code asked for
# (third-party probes, such as numba's look for scipy, do not count) and which
# were loaded all the same.
_PROBE = """
import importlib.util, json, os, sys

blocked = set(sys.argv[1].split(","))
ours = os.path.dirname(importlib.util.find_spec("apf_mujoco").origin) + os.sep
asked = []

def importer():
    f = sys._getframe(2)
    while f is not None and (
        f.f_code.co_filename.startswith("<frozen") or "importlib" in f.f_code.co_filename
    ):
        f = f.f_back
    return f.f_code.co_filename if f is not None else ""

class Block:
    @staticmethod
    def find_spec(name, path=None, target=None):
        top = name.partition(".")[0]
        if top in blocked:
            who = importer()
            if who.startswith(ours):
                asked.append(f"{name} by {who[len(ours):]}")
            raise ModuleNotFoundError(f"No module named {name!r} (blocked)", name=name)
        return None

sys.meta_path.insert(0, Block)
for module in sys.argv[2].split(","):
    importlib.import_module(module)
loaded = sorted(m for m in sys.modules if m.partition(".")[0] in blocked)
print(json.dumps({"asked": asked, "loaded": loaded}))
"""


def _import_without_extras(modules: list[str]) -> dict[str, list[str]]:
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, ",".join(NOT_CORE), ",".join(modules)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _modules_of(package: str) -> list[str]:
    folder = PACKAGE / package.removeprefix("apf_mujoco").strip(".").replace(".", "/")
    return [package] + [
        f"{package}.{p.stem}" for p in sorted(folder.glob("*.py")) if p.stem != "__init__"
    ]


def test_core_modules_import_no_extra() -> None:
    modules = ["apf_mujoco", *_modules_of("apf_mujoco.planning"), "apf_mujoco.sim.scene"]
    got = _import_without_extras(modules)
    assert got == {"asked": [], "loaded": []}


def test_simulation_and_cli_import_no_extra() -> None:
    got = _import_without_extras([*_modules_of("apf_mujoco.sim"), "apf_mujoco.cli"])
    assert got == {"asked": [], "loaded": []}


def test_bench_modules_import_on_a_core_install() -> None:
    # they need the extras only when a peer plan or an exact optimum is computed
    got = _import_without_extras(["apf_mujoco.bench.peers", "apf_mujoco.bench.shortest_path"])
    assert got == {"asked": [], "loaded": []}


# ------------------------------------------------------------------- extras
def test_require_missing_module_names_the_extra() -> None:
    with pytest.raises(MissingExtraError) as err:
        require("apf_mujoco_no_such_module", "plot", "a test figure")
    assert isinstance(err.value, ImportError)
    assert err.value.extra == "plot"
    assert err.value.module == "apf_mujoco_no_such_module"
    assert "pip install 'apf-mujoco[plot]'" in str(err.value)
    assert "a test figure" in str(err.value)


def test_require_returns_the_module_and_refuses_unknown_extras() -> None:
    assert require("json", "video", "x") is json
    with pytest.raises(ValueError, match="unknown extra"):
        require("json", "no-such-extra", "x")


def test_ompl_missing_is_a_missing_bench_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    from apf_mujoco.bench import peers
    from apf_mujoco.planning.world import WorldView

    monkeypatch.setitem(sys.modules, "ompl", None)  # import ompl -> ImportError
    assert not peers.ompl_available()
    with pytest.raises(peers.OMPLUnavailableError) as err:
        peers.plan_ompl(WorldView((6.0, 6.0), 0.2), (1.0, 1.0), (5.0, 5.0), clearance=0.2)
    assert isinstance(err.value, MissingExtraError)
    assert err.value.extra == "bench"
    assert "apf-mujoco[bench]" in str(err.value)


def test_extremitypathfinder_missing_is_a_missing_bench_extra(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from apf_mujoco.bench.shortest_path import shortest_path
    from apf_mujoco.planning.scenario import Box
    from apf_mujoco.planning.world import WorldView

    monkeypatch.setitem(sys.modules, "extremitypathfinder", None)
    open_world = WorldView((8.0, 6.0), 0.2)
    assert shortest_path(open_world, (1.0, 3.0), (7.0, 3.0)).length == pytest.approx(6.0)
    wall = WorldView((8.0, 6.0), 0.2, boxes=(Box((4.0, 3.0), (0.4, 3.0)),))
    with pytest.raises(MissingExtraError) as err:
        shortest_path(wall, (1.0, 3.0), (7.0, 3.0))
    assert err.value.extra == "bench"


def test_every_extra_is_declared_in_pyproject() -> None:
    extras = _pyproject()["project"]["optional-dependencies"]
    assert set(EXTRAS) <= set(extras)
    (itself,) = (r for r in extras["dev"] if _name(r) == "apf-mujoco")
    assert set(itself.partition("[")[2].partition("]")[0].split(",")) == set(EXTRAS)


# ---------------------------------------------------------------- package data
def test_robot_model_is_found_through_importlib_resources() -> None:
    from apf_mujoco.sim.scene import DEFAULT_ROBOT_XML

    found = resources.files("apf_mujoco.models") / "omni_base.xml"
    assert found.is_file()
    assert Path(str(found)).resolve() == DEFAULT_ROBOT_XML.resolve()
    assert "<mujoco" in found.read_text()


def test_robot_model_falls_back_to_the_source_tree(monkeypatch: pytest.MonkeyPatch) -> None:
    from apf_mujoco.sim import scene

    if not (ROOT / "models" / "omni_base.xml").is_file():
        pytest.skip("not a source tree")
    monkeypatch.setitem(sys.modules, "apf_mujoco.models", None)  # not installed
    assert scene._default_robot_xml() == ROOT / "models" / "omni_base.xml"


def test_scenarios_are_package_data() -> None:
    from apf_mujoco import scenarios

    names = scenarios.names()
    assert "paper_like" in names
    for name in names:
        assert (resources.files("apf_mujoco.scenarios") / f"{name}.yaml").is_file()


# ------------------------------------------------------------------ pyproject
def _pyproject() -> dict:
    tomllib = pytest.importorskip("tomllib")
    path = ROOT / "pyproject.toml"
    if not path.is_file():
        pytest.skip("not a source tree")
    return tomllib.loads(path.read_text())


def _name(requirement: str) -> str:
    """Distribution name of a PEP 508 requirement, normalised."""
    name = requirement.split(";")[0]
    for stop in "[<>=!~ (":
        name = name.split(stop)[0]
    return name.strip().lower().replace("_", "-")


def test_core_dependencies_are_exactly_planning_and_simulation() -> None:
    project = _pyproject()["project"]
    core = {_name(r): r for r in project["dependencies"]}
    assert set(core) == CORE
    extras = {_name(r) for reqs in project["optional-dependencies"].values() for r in reqs}
    assert not extras & set(core), "a core dependency is listed in an extra too"
    assert "<" not in core["numpy"].split(";")[0], "numpy must not be capped"
    for module in NOT_CORE:
        assert module.replace("_", "-") not in core


def test_ompl_is_limited_to_platforms_with_wheels() -> None:
    bench = _pyproject()["project"]["optional-dependencies"]["bench"]
    (ompl,) = (r for r in bench if _name(r) == "ompl")
    marker = ompl.partition(";")[2]
    assert "sys_platform" in marker and "platform_machine" in marker
    assert "win32" not in marker


def test_every_package_is_listed() -> None:
    setuptools = _pyproject()["tool"]["setuptools"]
    found = {
        ".".join(p.relative_to(PACKAGE.parent).parent.parts)
        for p in PACKAGE.rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    found.add("apf_mujoco.models")
    assert set(setuptools["packages"]) == found
    assert setuptools["package-dir"] == {"apf_mujoco.models": "models"}
    assert "*.xml" in setuptools["package-data"]["apf_mujoco.models"]
    assert "*.yaml" in setuptools["package-data"]["apf_mujoco.scenarios"]


def test_missing_extra_error_survives_pickling() -> None:
    """It must cross a process pool intact (``reproduce`` runs jobs in workers)."""
    import pickle

    err = MissingExtraError("ompl", "bench", "the peers")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is MissingExtraError and str(back) == str(err)
    assert (back.module, back.extra, back.what) == ("ompl", "bench", "the peers")


# numba reads NUMBA_CACHE_DIR when it is first imported; a process that imports
# it before apf_mujoco must still cache the kernels under the per-source-hash
# folder, not beside the sources (where a changed callee is not noticed).
_CACHE_PROBE = """
import os, sys
import numba  # first, as a user's own numba code would
import apf_mujoco
from apf_mujoco.planning import apf
print(os.environ["NUMBA_CACHE_DIR"])
print(apf.apf_steps._cache._cache_path)
"""


@pytest.mark.parametrize("numba_first", [True, False])
def test_kernels_are_cached_by_source_hash_whatever_was_imported_first(numba_first: bool) -> None:
    probe = _CACHE_PROBE if numba_first else _CACHE_PROBE.replace("import numba  #", "#")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=300, env=env
    )
    assert out.returncode == 0, out.stderr
    wanted, got = out.stdout.strip().splitlines()[-2:]
    assert Path(wanted).name.startswith("numba-"), wanted
    assert Path(got).is_relative_to(Path(wanted)), (got, wanted)
