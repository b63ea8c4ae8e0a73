"""The package's version (one owner: the package, the campaigns' provenance)."""

__version__ = "0.1.0"
