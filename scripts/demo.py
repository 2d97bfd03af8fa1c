#!/usr/bin/env python3
"""The window mission demo (``evaluation.demo``): PFC-BG flies a simulated M100 through a
window over MAVSDK against a SITL vehicle started in this process, then in-process in
simulated time beside Q-learning, actor-critic and the oracle, a new scene each episode;
it prints the trials until the correct action per state against the paper's "within three
trials" and writes the logs and PNG pictures under ``runs/`` (it says where).

    .venv/bin/python scripts/demo.py [--sitl-episodes N] [--episodes N] [--seed N] [--log-dir DIR]

``./dev demo`` runs this script; the installed command ``pfcbg-demo`` is the same.
"""

import sys

from evaluation.demo import main

if __name__ == "__main__":
    sys.exit(main())
