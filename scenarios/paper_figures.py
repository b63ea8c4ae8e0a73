#!/usr/bin/env python3
"""Reproduce the paper's Figs. 3-6 as PNG files (headless).

The same as the ``armftc-figures`` command (``armftc.apps.figures``); ``--help`` lists options.
"""

from armftc.apps.figures import cli

if __name__ == "__main__":
    cli()
