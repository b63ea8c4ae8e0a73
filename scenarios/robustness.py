#!/usr/bin/env python3
"""Robustness campaigns: controllers designed on the nominal vehicle against plants whose
parameters are drawn around it.

The same as the ``armftc-robustness`` command (``armftc.apps.robustness``); ``--help`` lists
options.
"""

from armftc.apps.robustness import cli

if __name__ == "__main__":
    cli()
