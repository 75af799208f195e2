"""Pictures of fixture configurations (SVG by hand, PNG through matplotlib).

Pure: a part, a kit, configurations (:class:`~enumerator.keys.Canonical`), which of
them, and their metric arrays where at hand in, a picture out (SPEC 8 dictionaries are
parsed at the edges, :func:`formats.spec8.parse_result`).
:mod:`viz.scene` turns them into drawing primitives in world coordinates (the key
frame of SPEC 3); :mod:`viz.render` writes those as SVG or PNG. Nothing here reads a
store, starts a job or serves HTTP.
"""

from viz.render import to_png, to_svg
from viz.scene import Scene, configuration_scene, family_scene

__all__ = ["Scene", "configuration_scene", "family_scene", "to_png", "to_svg"]
