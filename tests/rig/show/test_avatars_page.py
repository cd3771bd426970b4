"""docs/avatars.md's mapping table is the ARKit -> FACS table the senders and exports read."""
from __future__ import annotations

import re

from repo import ROOT

from devices.arkit import BLENDSHAPES
from rig.mapping.face_table import load_face_table


def test_the_pages_mapping_is_the_shipped_table():
    text = (ROOT / "docs" / "avatars.md").read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    pairs = {}
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        for shape, au in zip(cells[::2], cells[1::2]):
            if shape.strip("`") in BLENDSHAPES:
                pairs[shape.strip("`")] = au.strip("`") if au.startswith("`") else None
    routes = load_face_table().routes()
    assert set(pairs) == set(BLENDSHAPES)
    assert pairs == {name: (routes[name].targets[0] if routes[name].targets else None) for name in BLENDSHAPES}
    assert re.search(r"faces export \S+ --avatar avatar\.vrm --out animated\.glb", text)
