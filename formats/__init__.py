"""File formats at the edges: the readers and writers of the files fixvise takes and gives.

The file's bytes are parsed here; the values are validated where their concept lives
(:mod:`enumerator.model` for parts and kits). Every layer above the model may import
this package; it imports nothing from ``db``, ``jobs`` or ``api``.
"""
