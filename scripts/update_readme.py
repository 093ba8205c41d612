"""Rewrite the results tables of README.md from the JSON the project's scripts saved (never by hand):
``python scripts/update_readme.py [--results results] [--readme README.md]``.

The generators live in ``exo_gym/experiments/readme_tables.py``.
"""

import sys
from pathlib import Path

from exo_gym.experiments import readme_tables

if __name__ == "__main__":
    readme_tables.ROOT = Path(__file__).resolve().parents[1]
    sys.exit(readme_tables.main())
