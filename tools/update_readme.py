"""Put "What the benchmark finds" into README.md from make run's reports (make readme)."""

import json
import sys
from pathlib import Path

import pandas as pd

from pathbench.report.plots import save
from pathbench.report.plots_analysis import delay_maps
from pathbench.report.readme import findings_block, run_time_text, splice, splice_run_time

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import speed_table  # benchmarks/ is not a package: found through sys.path

ROOT = Path(__file__).resolve().parent.parent
readme = ROOT / "README.md"
block = findings_block(ROOT / "results/compare/report", ROOT / "results/paper/report",
                       ROOT / "results/longitudinal/report",
                       ROOT / "results/identify/report",
                       ROOT / "results/robustness/report",
                       ROOT / "results/long_drive/report")  # fmt: skip
readme.write_text(splice(readme.read_text(encoding="utf-8"), block), encoding="utf-8")
# the README's figure is the comparison's held-out heatmap, copied from the same report
fig = ROOT / "results/compare/report/heatmap_tracking_test.png"
(ROOT / "docs/compare_tracking_test.png").write_bytes(fig.read_bytes())
# the README's stability maps: the delay maps of make run's pathbench analyze runs
maps = {
    p.parent.name: pd.read_parquet(p)
    for p in sorted((ROOT / "results/analyze").glob("*/analyze.parquet"))
}
if maps:
    save(delay_maps(maps), ROOT / "docs/analysis_delay_maps.png")
run = ROOT / "results/run.json"
if run.is_file():  # make run's own duration (tools/run_time.py)
    text = run_time_text(json.loads(run.read_text(encoding="utf-8")))
    readme.write_text(splice_run_time(readme.read_text(encoding="utf-8"), text),
                      encoding="utf-8")  # fmt: skip
speed = speed_table.block_from(ROOT)
if speed is not None:  # the speed table, from make bench's results/bench.json
    readme.write_text(speed_table.splice(readme.read_text(encoding="utf-8"), speed),
                      encoding="utf-8")  # fmt: skip
print(
    f"updated {readme} and docs/compare_tracking_test.png"
    + ("" if speed is None else " (speed table from results/bench.json)")
)
