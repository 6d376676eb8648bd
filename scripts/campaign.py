#!/usr/bin/env python
"""Randomized safety campaign (same as `esocbf-gym campaign`; see esocbf_gym/experiments/campaign.py).

    python scripts/campaign.py --episodes 100 --workers 2 --out results/campaign
"""

import sys

from esocbf_gym.experiments.campaign import main

if __name__ == "__main__":
    sys.exit(main())
