#!/usr/bin/env python3
"""Reproduce the paper's Table 5, figures and joint files: the same job as ``pinleg reproduce``.

    python scripts/reproduce_paper.py --out results/paper [--samples 501] [--seed 0] [--methods a,b] [--repeats N]
    python scripts/reproduce_paper.py --out results/paper --docs docs   # also rewrite the docs' measured tables

Every option of ``pinleg reproduce`` is accepted (``--help``); this script calls :func:`pinleg.app.reproduce.run`
through the same command-line front end, so errors are one line on stderr with a non-zero exit status.
"""

import sys

from pinleg.app.cli import main

if __name__ == "__main__":
    sys.exit(main(["reproduce", *sys.argv[1:]]))
