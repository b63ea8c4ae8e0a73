#!/usr/bin/env python3
"""The paper's helix with ARM-FTC (or another controller) on a plant, recorded to Rerun.

The same as the ``armftc-helix`` command (``armftc.apps.helix``); ``--help`` lists options.
"""

from armftc.apps.helix import cli

if __name__ == "__main__":
    cli()
