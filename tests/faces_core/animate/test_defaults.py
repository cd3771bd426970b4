import pytest

from faces_core.animate.defaults import DEFAULT_FILE, parse_defaults, read_defaults
from faces_base.errors import FileFormatError, UserError

SPEC8 = """\
XMAX 250                  /* frame width */
BCOLOR 0.0 0.0 0.0        /* background colour */
LT_INTENSITY 1.0          /* light source intensity */
LT_ORIGIN 0.0 0.0 -1.0    /* light source position */
LT_COLOR 1.0 1.0 1.0      /* light source colour */
MATERIAL skin
COLOR 1.0 1.0 1.0
MATERIAL hair
COLOR 0.29 0.0 0.0
MATERIAL eye_col
COLOR 0.35 0.0 0.0
MATERIAL lip_col
COLOR 1.0 0.4 0.3
PRIMITIVE face            /* object name */
TYPE MESH                 /* type of primitive */
PTS_FILE new_face.pts     /* associated data-file */
DISPLAY face
MADE_OF skin
DISPLAY eyebrows
MADE_OF hair
DISPLAY eyes
MADE_OF eye_col
DISPLAY lips
MADE_OF lip_col
"""


def test_shipped_file_gives_the_thesis_values():
    d = read_defaults()
    assert d.source == str(DEFAULT_FILE)
    assert d.frame_size == (250, 250)
    assert d.background == (0.0, 0.0, 0.0)
    assert d.light_intensity == 1.0 and d.light_color == (1.0, 1.0, 1.0)
    assert d.light_origin == (0.0, 0.0, -1.0)
    assert d.light_direction == (0.0, 0.0, 1.0)  # towards the viewer: the face is lit from the front
    assert d.skin == (1.0, 1.0, 1.0)
    assert d.hair == (0.29, 0.0, 0.0)
    assert d.eye_col == (0.35, 0.0, 0.0)
    assert d.lip_col == (1.0, 0.4, 0.3)
    assert d.primitives["face"].type == "MESH"
    assert d.primitives["face"].pts_file.name == "new_face.pts"


def test_spec8_text_parses_like_the_shipped_file(tmp_path):
    path = tmp_path / "defaults.txt"
    path.write_text(SPEC8)
    d, shipped = read_defaults(path), read_defaults()
    for attr in ("frame_size", "background", "light_direction", "skin", "hair", "eye_col", "lip_col", "display"):
        assert getattr(d, attr) == getattr(shipped, attr)
    assert d.primitives["face"].pts_file == tmp_path / "new_face.pts"


def test_overrides_and_extensions():
    d = parse_defaults("XMAX 640\nYMAX 480\nLT_ORIGIN 1 0 -1\nMATERIAL tan\nCOLOR 0.8 0.6 0.4\n"
                       "DISPLAY face\nMADE_OF tan\n")
    assert d.frame_size == (640, 480)
    x, y, z = d.light_direction
    assert x == pytest.approx(2 ** -0.5) and z == pytest.approx(2 ** -0.5) and y == 0
    assert d.skin == (0.8, 0.6, 0.4)
    assert d.hair == (0.29, 0.0, 0.0)  # what the file leaves out keeps the thesis's value


@pytest.mark.parametrize("text, line, words", [
    ("XMAX 250\nZOOM 2\n", 2, ["ZOOM", "XMAX", "MADE_OF"]),
    ("XMAX wide\n", 1, ["XMAX", "wide"]),
    ("XMAX 0\n", 1, ["XMAX"]),
    ("BCOLOR 0 0\n", 1, ["three numbers"]),
    ("BCOLOR 0 0 2\n", 1, ["[0, 1]"]),
    ("LT_ORIGIN 0 0 0\n", 1, ["direction"]),
    ("LT_INTENSITY -1\n", 1, [">= 0"]),
    ("COLOR 1 1 1\n", 1, ["MATERIAL"]),
    ("MATERIAL x\nCOLOR 1 1 1\nCOLOR 1 0 1\n", 3, ["already"]),
    ("MATERIAL chrome\nDISPLAY face\nMADE_OF skin\n", 1, ["no COLOR"]),
    ("MADE_OF skin\n", 1, ["DISPLAY"]),
    ("DISPLAY face\nMADE_OF velvet\n", 2, ["velvet", "skin"]),
    ("TYPE MESH\n", 1, ["PRIMITIVE"]),
    ("/* open\nXMAX 3\n", 1, ["never closed"]),
])
def test_errors_name_file_and_line(tmp_path, text, line, words):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(FileFormatError) as info:
        read_defaults(path)
    assert info.value.line == line
    assert str(info.value).startswith(f"{path}:{line}: ")
    for word in words:
        assert word in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(UserError, match="not found"):
        read_defaults(tmp_path / "none.txt")
