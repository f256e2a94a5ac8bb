"""What a wheel ships: every package of the source tree, the built-in courses and campaigns
and the starter files; and the built-in names resolve from the installed package."""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pandas as pd
import pytest
import tomllib

ROOT = Path(__file__).parent.parent
CONF = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
#: the folders of files shipped under a package name (pathbench/core/resources.py finds them)
DATA = dict(CONF["package-dir"])


def _data_packages(listed: set[str]) -> set[str]:
    return {p for p in listed if any(p == d or p.startswith(d + ".") for d in DATA)}


def test_the_package_list_names_every_package_of_the_tree():
    from setuptools import find_packages

    listed = set(CONF["packages"])
    assert listed - _data_packages(listed) == set(find_packages(str(ROOT), include=["pathbench*"]))
    assert DATA == {"pathbench.course_files": "courses", "pathbench.campaign_data": "campaigns",
                    "pathbench.example_files": "examples/starter"}  # fmt: skip
    for pkg, folder in DATA.items():  # every subfolder of a data folder ships as well
        dirs = [d for d in (ROOT / folder).rglob("*") if d.is_dir() and d.name != "__pycache__"]
        subs = {".".join([pkg, *d.relative_to(ROOT / folder).parts]) for d in dirs}
        assert {p for p in listed if p.startswith(pkg + ".")} == subs, pkg


def test_built_in_courses_are_found_from_any_folder(tmp_path):
    """No ./courses here: the courses come from the package data."""
    code = "from pathbench.model.courses import course_names; print(course_names())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, check=True)  # fmt: skip
    names = ast.literal_eval(out.stdout)  # a printed list of str
    assert {"straight", "lane_change", "circle", "sinusoid", "loop", "road_3km"} <= set(names)
    # a user folder is searched first: its file shadows the built-in one
    (tmp_path / "courses").mkdir()
    (tmp_path / "courses" / "straight.yaml").write_text("kind: straight\nlength: 42\n")
    code = "from pathbench.model.courses import load_course; print(load_course('straight').length)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, check=True)  # fmt: skip
    assert float(out.stdout) == 42.0


# ------------------------------------------------------------------ the built wheel
@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A wheel built (pip, isolated build) from a copy of the files pyproject.toml names,
    so the checkout gets no build/ or egg-info."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    skip = shutil.ignore_patterns("__pycache__", "*.pyc")
    for folder in ["pathbench", *DATA.values()]:
        shutil.copytree(ROOT / folder, src / folder, ignore=skip)
    for f in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / f, src / f)
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", str(src), "-w", str(tmp)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (whl,) = tmp.glob("pathbench-*.whl")
    return whl


@pytest.mark.slow
def test_the_wheel_holds_the_courses_campaigns_and_starter_files(wheel):
    """Every file of each data folder (the campaigns' claims/ and fragments/ too), under its
    package name."""
    names = set(zipfile.ZipFile(wheel).namelist())
    for pkg, folder in DATA.items():
        want = {f"{pkg.replace('.', '/')}/{f.relative_to(ROOT / folder).as_posix()}"
                for f in (ROOT / folder).rglob("*")
                if f.is_file() and "__pycache__" not in f.parts}  # fmt: skip
        assert want <= names, sorted(want - names)
    assert {"pathbench/campaign_data/smoke.yaml", "pathbench/campaign_data/claims/paper.yaml",
            "pathbench/campaign_data/fragments/longitudinal_matched.yaml",
            "pathbench/example_files/pure_pursuit_ff.py",
            "pathbench/example_files/campaign.yaml"} <= names  # fmt: skip


@pytest.mark.slow
def test_builtin_names_resolve_from_the_installed_package(wheel, tmp_path):
    """The wheel unpacked as site-packages and first on the path, run from an empty folder:
    ``pathbench run smoke`` runs the packaged campaign, ``pathbench init`` writes the packaged
    starter files, and the written campaign validates."""
    site, work = tmp_path / "site", tmp_path / "work"
    zipfile.ZipFile(wheel).extractall(site)
    work.mkdir()
    # the Python model: the same results, no compiling for the new location of the source
    env = {**os.environ, "PYTHONPATH": str(site), "PATHBENCH_JIT": "0"}

    def pb(*args: str) -> str:
        proc = subprocess.run([sys.executable, "-m", "pathbench", *args], capture_output=True,
                              text=True, timeout=600, cwd=work, env=env)  # fmt: skip
        assert proc.returncode == 0, proc.stdout + proc.stderr
        return proc.stdout

    code = "import pathbench.campaign.files as c, pathbench.campaign.starter as s; " \
           "print(c.__file__, c.PACKAGE_CAMPAIGNS, s.PACKAGE_STARTER)"  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=work, env=env, check=True).stdout.split()  # fmt: skip
    assert out == [str(site / "pathbench/campaign/files.py"), str(site / "pathbench/campaign_data"),
                   str(site / "pathbench/example_files")]  # fmt: skip
    assert "pathbench run smoke" in pb("list", "campaigns")
    pb("run", "smoke", "--out", "results/smoke")
    manifest = json.loads((work / "results/smoke/manifest.json").read_text())
    assert manifest["campaign_file"] == str(site / "pathbench/campaign_data/smoke.yaml")
    df = pd.read_parquet(work / "results/smoke/metrics.parquet")
    assert len(df) == 36 and (df["status"] == "ok").all()
    pb("init", "my_bench")
    for f in ("campaign.yaml", "pure_pursuit_ff.py", "test_pure_pursuit_ff.py"):
        assert (work / "my_bench" / f).read_bytes() == (ROOT / "examples/starter" / f).read_bytes()
    assert "12 jobs" in pb("validate", "my_bench/campaign.yaml")
