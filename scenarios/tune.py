#!/usr/bin/env python3
"""Robust gain tuning: CMA-ES over a campaign's uncertain vehicles, validated on unseen ones.

The same as the ``armftc-tune`` command (``armftc.apps.tune``); ``--help`` lists options.
"""

from armftc.apps.tune import cli

if __name__ == "__main__":
    cli()
