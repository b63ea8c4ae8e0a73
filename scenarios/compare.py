#!/usr/bin/env python3
"""How do the controllers hold up when the plant is richer than their design model?

The same as the ``armftc-compare`` command (``armftc.apps.compare``); ``--help`` lists options.
"""

from armftc.apps.compare import cli

if __name__ == "__main__":
    cli()
