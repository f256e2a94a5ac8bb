"""Put "What the benchmark finds" into README.md from make run's reports (make readme)."""

from pathlib import Path

from pathbench.report.readme import findings_block, splice

ROOT = Path(__file__).resolve().parent.parent
readme = ROOT / "README.md"
block = findings_block(ROOT / "results/compare/report", ROOT / "results/paper/report")
readme.write_text(splice(readme.read_text(encoding="utf-8"), block), encoding="utf-8")
print(f"updated {readme}")
