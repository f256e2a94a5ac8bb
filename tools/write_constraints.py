"""Write constraints.txt from a resolved environment (``make lock``).

Usage: ``python tools/write_constraints.py ENV_PYTHON OUT`` — every package ENV_PYTHON has
(but pathbench itself), pinned, each marked with ENV_PYTHON's ``major.minor``, so other
Pythons are not held to versions resolved for this one.
"""

import subprocess
import sys
from pathlib import Path

HEADER = """\
# The versions make run and make test install (pip install -c constraints.txt): the ones this
# checkout's results and README were made with. Resolved on Python {py}; other Pythons get
# the newest versions pyproject.toml allows (see Reproducibility in docs/getting-started.md).
# make lock writes this file again from a fresh resolve.
"""


def main(env_python: str, out: Path) -> None:
    py = subprocess.run([env_python, "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
                        capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    frozen = subprocess.run([env_python, "-m", "pip", "freeze", "--exclude-editable"],
                            capture_output=True, text=True, check=True).stdout  # fmt: skip
    pins = [ln for ln in frozen.splitlines()
            if "==" in ln and not ln.lower().startswith("pathbench")]  # fmt: skip
    body = "".join(f'{ln} ; python_version == "{py}"\n' for ln in sorted(pins, key=str.lower))
    out.write_text(HEADER.format(py=py) + body, encoding="utf-8")
    print(f"wrote {out}: {len(pins)} pins for Python {py}")


if __name__ == "__main__":
    main(sys.argv[1], Path(sys.argv[2]))
