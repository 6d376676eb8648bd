#!/usr/bin/env python
"""Same as `esocbf-gym compare RUN_DIR...`: evaluate runs filtered and unfiltered, table + plots.

Example: python scripts/compare.py runs/ppo_* --episodes 10 --out docs/results/learning
"""

import sys

from esocbf_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["compare", *sys.argv[1:]]))
