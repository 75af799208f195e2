"""CLI sub-commands; each module defines ``register(subparsers)``.

:data:`fixvise.cli.COMMANDS` lists them; one that fails to import is a bug, not a
missing optional feature, so no import is guarded.
"""
