"""Put "What the benchmark finds" into README.md from make run's reports (make readme)."""

from pathlib import Path

from pathbench.report.readme import findings_block, splice

ROOT = Path(__file__).resolve().parent.parent
readme = ROOT / "README.md"
block = findings_block(ROOT / "results/compare/report", ROOT / "results/paper/report")
readme.write_text(splice(readme.read_text(encoding="utf-8"), block), encoding="utf-8")
# the README's figure is the comparison's held-out heatmap, copied from the same report
fig = ROOT / "results/compare/report/heatmap_tracking_test.png"
(ROOT / "docs/compare_tracking_test.png").write_bytes(fig.read_bytes())
print(f"updated {readme} and docs/compare_tracking_test.png")
