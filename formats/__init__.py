"""File formats at the edges: the readers and writers of the files fixvise takes and gives.

The file's bytes are parsed here; the values are validated where their concept lives
(:mod:`enumerator.model` for parts and kits). Every layer above the model may import
this package; it imports nothing from ``db``, ``jobs`` or ``api``.
"""

# The DXF layer that holds a part's profile unless the manifest or settings say otherwise
# (here, not in formats.dxf, so that the settings can name it without importing ezdxf).
PROFILE_LAYER = "PROFILE"
