"""The docs site: its generated references are the program's, and it builds strictly.

The pages' examples are run by tests/test_readme.py (README.md and every page of docs/).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent


def test_the_generated_references_are_the_programs():
    """docs/reference/cli.md, campaign.md and study.md equal what the code gives (make docs)."""
    out = subprocess.run([sys.executable, str(ROOT / "tools/make_docs.py"), "--check"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_campaign_reference_names_every_key_with_its_unit():
    from pathbench.campaign.reference import campaign_reference
    from pathbench.control.trackers import TRACKERS

    page = campaign_reference()
    assert "| `initial_heading_deg` | float | 0 | deg |" in page  # degrees at the edge
    assert "| `dt` | float | 0.01 | s | integration step |" in page
    for name in TRACKERS.names():
        assert f"### `{name}`" in page
    assert "| `k` | float | 2.5 | 1/s |" in page or "### `stanley`" in page


def test_the_study_reference_is_the_loaders_table(tmp_path):
    """Issue 28: the study page is generated from the tables the loader checks against, so a
    key the page lists loads and a key it does not list is refused."""
    from pathbench.core.errors import ConfigError
    from pathbench.studies.reference import study_reference
    from pathbench.studies.study import BLOCK_KEYS, STUDY_KEYS, load_study

    page = study_reference()
    for key in (*STUDY_KEYS, *BLOCK_KEYS, "budget", "comfort_weight", "initial_offset"):
        assert f"| `{key}` |" in page, key
    text = (ROOT / "campaigns" / "compare_smoke.yaml").read_text(encoding="utf-8")
    f = tmp_path / "s.yaml"
    f.write_text(text.replace("study:\n", "study:\n  marginn: 0.1\n", 1), encoding="utf-8")
    with pytest.raises(ConfigError, match="did you mean 'margin'"):
        load_study(f)


def test_every_page_is_in_the_site_and_every_link_resolves():
    """mkdocs.yml's nav names every page of docs/ once; every relative link of the README
    and the pages names a file that exists."""
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    named = re.findall(r":\s*([\w/.-]+\.md)\s*$", nav, re.M)
    pages = sorted(p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md"))
    assert sorted(named) == pages
    for page in [ROOT / "README.md", *(ROOT / "docs").rglob("*.md")]:
        text = page.read_text(encoding="utf-8")
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
            if "://" in target:
                continue
            assert (page.parent / target).exists(), f"{page.relative_to(ROOT)}: {target}"


@pytest.mark.slow
def test_the_site_builds_strictly(tmp_path):
    """``mkdocs build --strict``: a broken link, a missing page or a docstring the API page
    cannot read fails it."""
    mkdocs = shutil.which("mkdocs", path=str(Path(sys.executable).parent))
    if mkdocs is None:
        pytest.skip("mkdocs is not installed (pip install -e '.[test]' installs it)")
    out = subprocess.run([mkdocs, "build", "--strict", "--site-dir", str(tmp_path / "site")],
                         cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    page = (tmp_path / "site" / "reference" / "api" / "index.html").read_text(encoding="utf-8")
    assert "RunSpec" in page and "create" in page
