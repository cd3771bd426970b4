"""OSC arguments decoded from literal bytes (OSC 1.0: big-endian 32-bit words), raw values
checked: an int or a float read in the wrong byte order would still make a button press
or a value, so only the raw value shows it."""
from __future__ import annotations

from devices.osc import OscDecoder

# "/found\0\0" ",i\0\0" then the int 0x00000102 (258), big-endian
FOUND_258 = b"/found\x00\x00" + b",i\x00\x00" + b"\x00\x00\x01\x02"
FOUND_0 = b"/found\x00\x00" + b",i\x00\x00" + b"\x00\x00\x00\x00"
# "/faces/AU12\0" ",f\0\0" then 0x3f400000 (0.75)
AU12_075 = b"/faces/AU12\x00" + b",f\x00\x00" + b"\x3f\x40\x00\x00"
# "/gesture/jaw\0\0\0\0" ",i\0\0" then -2 (0xfffffffe): FaceOSC's ints are numbers too
JAW_MINUS_2 = b"/gesture/jaw\x00\x00\x00\x00" + b",i\x00\x00" + b"\xff\xff\xff\xfe"


def test_an_int_argument_keeps_its_raw_value():
    (pressed,) = OscDecoder("faceosc", "cam").feed(FOUND_258, 1.0)
    assert (pressed.control, pressed.kind, pressed.pressed, pressed.raw) == ("faceosc:found", "button", True, 258)
    (released,) = OscDecoder("faceosc", "cam").feed(FOUND_0, 2.0)
    assert (released.pressed, released.raw) == (False, 0)


def test_a_negative_int_is_a_signed_big_endian_word():
    (jaw,) = OscDecoder("faceosc", "cam").feed(JAW_MINUS_2, 0.5)
    assert (jaw.control, jaw.value) == ("faceosc:jaw", -2.0)


def test_a_float_argument_keeps_its_bits_as_the_raw_value():
    (au,) = OscDecoder("faces", "rig").feed(AU12_075, 0.0)
    assert (au.control, au.value, au.raw) == ("au:AU12", 0.75, 0x3F400000)
