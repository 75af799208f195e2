"""Fixture-vise configuration enumeration: geometry, pose solving, validity, keys.

Pure functions over numpy arrays; no I/O. The contract is SPEC.md.
"""

from enumerator.model import Kit, Part, parse_kit, parse_part

__all__ = ["Kit", "Part", "parse_kit", "parse_part"]
