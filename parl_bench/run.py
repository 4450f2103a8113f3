"""`python parl_bench/run.py [--quick] ...`: the bench as a script, the same as `python -m parl_bench`
from the repository root (parl_bench/ is not installed: pyproject installs parl* only)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # the checkout, for `import parl_bench`

from parl_bench import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
