"""File formats at the edges: the readers and writers of the files fixvise takes and gives.

Every layer may import this package; it imports nothing from ``db``, ``jobs`` or ``api``.
"""
