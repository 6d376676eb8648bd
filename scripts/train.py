#!/usr/bin/env python
"""Same as `esocbf-gym train ...` (for running from a source checkout without the console script).

Example: python scripts/train.py --algo ppo --filter eso-cbf --env PandaReach-v0 \
    --timesteps 100000 --seed 0 --out runs/ppo_filter_s0
"""

import sys

from esocbf_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
