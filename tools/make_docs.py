"""Write the generated pages of the docs site (``make docs``, before ``mkdocs build``).

``docs/reference/cli.md`` from the typer app, ``docs/reference/campaign.md`` from the
campaign's dataclasses and registries and ``docs/reference/study.md`` from the study's key
tables and its tuning dataclasses; ``--check`` writes nothing and exits 1 naming a page
that differs (``tests/test_docs.py`` runs the same comparison).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def pages() -> dict[Path, str]:
    from pathbench.campaign.reference import campaign_reference
    from pathbench.cli.reference import cli_reference
    from pathbench.studies.reference import study_reference

    ref = ROOT / "docs" / "reference"
    return {
        ref / "cli.md": cli_reference(),
        ref / "campaign.md": campaign_reference(),
        ref / "study.md": study_reference(),
    }


def main(argv: list[str]) -> int:
    stale = []
    for path, text in pages().items():
        old = path.read_text(encoding="utf-8") if path.is_file() else None
        if old == text:
            continue
        if "--check" in argv:
            stale.append(str(path.relative_to(ROOT)))
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path.relative_to(ROOT)}")
    if stale:
        print(f"out of date: {', '.join(stale)} (run make docs)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
