"""The code digest covers what changes results, and only that (issue 28, item 5)."""

from __future__ import annotations

import shutil
from pathlib import Path

from pathbench.results.store import PRESENTATION, code_digest

PKG = Path(__file__).parent.parent / "pathbench"


def _copy(tmp_path: Path) -> Path:
    dest = tmp_path / "pathbench"
    shutil.copytree(PKG, dest, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def test_editing_a_report_section_or_a_figure_reruns_nothing(tmp_path):
    root = _copy(tmp_path)
    before = code_digest(root)
    for rel in ("plots/runs.py", "report/sections/failures.py", "cli/app.py", "cli/render.py"):
        (root / rel).write_text((root / rel).read_text() + "\n# a new caption\n")
    assert code_digest.__wrapped__(root) == before


def test_editing_the_model_a_tracker_a_metric_or_the_expansion_reruns_the_jobs(tmp_path):
    root = _copy(tmp_path)
    before = code_digest(root)
    seen = {before}
    for rel in ("model/vehicle/models.py", "control/trackers/stanley.py", "sim/metrics.py",
                "campaign/schema.py", "sim/loop.py", "core/numerics.py"):  # fmt: skip
        (root / rel).write_text((root / rel).read_text() + "\n# changed\n")
        now = code_digest.__wrapped__(root)
        assert now not in seen, rel
        seen.add(now)


def test_the_presentation_modules_exist():
    """Each excluded prefix names real source (a rename would silently widen the digest)."""
    rels = [p.relative_to(PKG).as_posix() for p in PKG.rglob("*.py")]
    for prefix in PRESENTATION:
        assert any(r.startswith(prefix) for r in rels), prefix
