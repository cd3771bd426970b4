from faces_base.wording import count


def test_one_is_singular_and_every_other_count_plural():
    assert count(1, "device") == "1 device"
    assert [count(n, "device") for n in (0, 2, 11)] == ["0 devices", "2 devices", "11 devices"]
    assert count(1, "metamorphosis", "metamorphoses") == "1 metamorphosis"
    assert count(3, "metamorphosis", "metamorphoses") == "3 metamorphoses"
    assert count(-1, "frame") == "-1 frames"
