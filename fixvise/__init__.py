"""fixvise: modular fixture-vise planning for product families."""

__version__ = "0.1.0"
