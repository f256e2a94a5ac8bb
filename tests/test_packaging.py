"""What a wheel ships: every package of the source tree, and the built-in courses."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import tomllib

ROOT = Path(__file__).parent.parent


def test_the_package_list_names_every_package_of_the_tree():
    from setuptools import find_packages

    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(conf["packages"])
    assert listed - {"pathbench.course_files"} == set(
        find_packages(str(ROOT), include=["pathbench*"])
    )
    assert conf["package-dir"]["pathbench.course_files"] == "courses"


def test_built_in_courses_are_found_from_any_folder(tmp_path):
    """No ./courses here: the courses come from the package data."""
    code = "from pathbench.courses import PACKAGE_COURSES, course_names; print(course_names())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, check=True)  # fmt: skip
    names = ast.literal_eval(out.stdout)  # a printed list of str
    assert {"straight", "lane_change", "circle", "sinusoid", "loop"} <= set(names)
    # a user folder is searched first: its file shadows the built-in one
    (tmp_path / "courses").mkdir()
    (tmp_path / "courses" / "straight.yaml").write_text("kind: straight\nlength: 42\n")
    code = "from pathbench.courses import load_course; print(load_course('straight').length)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, check=True)  # fmt: skip
    assert float(out.stdout) == 42.0
