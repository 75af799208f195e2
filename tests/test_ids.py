"""Short fixture ids: stable, from the kit and the key only (issue 17)."""

from __future__ import annotations

import re

from enumerator.model import parse_kit
from ranking.ids import ALPHABET, fixture_id

KIT = {"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.5]}
KEY = "L:0,0,1500000;0,1,1500000|R:0,1,1500000;2,0,1500000"


def test_the_id_is_stable_short_and_readable() -> None:
    fid = fixture_id(KIT, KEY)
    # a printed sheet keeps this id: it must not change between versions
    assert fid == "F-3QKA84"
    assert re.fullmatch(rf"F-[{ALPHABET}]{{6}}", fid)
    assert not set("ILOU") & set(ALPHABET)


def test_the_id_depends_on_the_whole_kit_and_the_key_only() -> None:
    fid = fixture_id(KIT, KEY)
    assert fixture_id(parse_kit(KIT), KEY) == fid  # a Kit or its JSON form
    assert fixture_id({**KIT, "lx": 10, "sigma_min": 10.0, "name": "shop A"}, KEY) == fid
    assert fixture_id({**KIT, "radii": [2.5, 3.0]}, KEY) != fid
    assert fixture_id(KIT, KEY.replace("2,0", "3,0")) != fid
