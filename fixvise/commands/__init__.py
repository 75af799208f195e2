"""CLI sub-commands; each module defines ``register(subparsers)``.

Modules are listed in ``COMMANDS``; one that fails to import is a bug, not a
missing optional feature, so no import is guarded.
"""

COMMANDS: list[str] = [
    "enumerate_cmd",
    "rank_cmd",
    "db_cmd",
    "family_cmd",
    "plan_cmd",
    "serve_cmd",
    "show_cmd",
    "sheet_cmd",
    "keys_cmd",
]
