"""HID output report fields declared in a file: where a motor fader's position or an LED goes.

A device's report descriptor places its input fields (devices.hid_descriptor.HidField: a
report ID, where the bits start, how many, their logical range). The output fields the rig
writes (rig.show.feedback) are declared in the same terms, one table a field, in a mapping
(``[[devices.NAME.output]]``) or in the device's HID profile (``output = [...]``,
devices.hid_profiles). `KEYS` says once what each key may hold (faces_base.fields);
`output_layout` checks a list of tables and gives the `HidLayout` the output reports are
built with (devices.hid_reports.output_report).
"""
from __future__ import annotations

from devices.hid_descriptor import HidField, HidLayout
from faces_base.fields import REQUIRED, FieldError, Key, Text, Whole, WholePair, unknown_key

#: a report's bytes after its ID (USB full speed: 64; high speed: 1024)
MAX_REPORT_BYTES = 1024
#: the positions of one field beyond the first (a 16-bit fader's travel)
MAX_OUTPUT_STEPS = 65535

KEYS: dict[str, Key] = {
    "control": Key(Text(100, noun="a control name"), REQUIRED, "the control whose position (a fader) or "
                   "light (a button's LED) the field holds, as the device's events name it",
                   kind='a control name like "slider:1"'),
    "report": Key(Whole(0, 255, "a report ID"), 0, "the output report (0: the device numbers no reports)"),
    "byte": Key(Whole(0, MAX_REPORT_BYTES - 1, "a byte offset"), REQUIRED,
                "where the field starts, in bytes after the report ID"),
    "bit": Key(Whole(0, 7, "a bit"), 0, "the field's first bit in that byte (0: the lowest)"),
    "width": Key(Whole(1, 32, "a number of bits"), REQUIRED, "the field's width in bits (little-endian)"),
    "range": Key(WholePair(-(1 << 31), (1 << 32) - 1, "[low, high] whole raw values with low < high"),
                 REQUIRED, "the raw values of the field's travel (a negative low: two's complement; a "
                 f"button's LED: low off, high on); at most {MAX_OUTPUT_STEPS + 1} positions"),
    "length": Key(Whole(1, MAX_REPORT_BYTES, "a number of bytes"), None,
                  "the report's length after its ID, when longer than its fields reach",
                  default_text="to the end of its last field"),
}


class OutputError(ValueError):
    """A declared output field that does not fit: which table (from 0), which key, and why."""

    def __init__(self, index: int, key: str | None, message: str):
        super().__init__(message)
        self.index, self.key, self.message = index, key, message


def output_layout(rows: object, where: str = "[[devices.NAME.output]]") -> HidLayout:
    """The layout of the output fields `rows` declare (a list of tables); OutputError names the
    table and key of the first mistake (`where` is how the file calls the tables)."""
    if not isinstance(rows, list) or not rows or not all(isinstance(row, dict) for row in rows):
        raise OutputError(0, None, f"expected {where} tables (control, report, byte, width, range)")
    fields: list[HidField] = []
    lengths: dict[int, int] = {}
    asked: dict[int, tuple[int, int]] = {}   # report ID -> (length asked, the table asking)
    for i, row in enumerate(rows):
        spec = _checked(i, row, where)
        lo, hi = spec["range"]
        width = spec["width"]
        fits = (-(1 << (width - 1)) <= lo and hi < 1 << (width - 1)) if lo < 0 else hi < 1 << width
        if not fits:
            raise OutputError(i, "range", f"[{lo}, {hi}] does not fit in {width} bits "
                              f"({'signed' if lo < 0 else 'unsigned'})")
        if hi - lo > MAX_OUTPUT_STEPS:
            raise OutputError(i, "range", f"[{lo}, {hi}] has {hi - lo + 1} positions; a field has at most "
                              f"{MAX_OUTPUT_STEPS + 1}")
        control, report = spec["control"], spec["report"]
        start = spec["byte"] * 8 + spec["bit"]
        for other in fields:
            if other.control == control:
                raise OutputError(i, "control", f"{control!r} is declared twice")
            if other.report_id == report and start < other.bit_offset + other.bit_size \
                    and other.bit_offset < start + width:
                raise OutputError(i, "byte", f"overlaps the bits of {other.control!r} in report {report}")
        fields.append(HidField(control, report, start, width, lo, hi, 0, 0))
        lengths[report] = max(lengths.get(report, 0), (start + width + 7) // 8)
        if spec["length"] is not None:
            if report in asked and asked[report][0] != spec["length"]:
                raise OutputError(i, "length", f"report {report} is {asked[report][0]} bytes long by output "
                                  f"{asked[report][1] + 1}, not {spec['length']}")
            asked[report] = (spec["length"], i)
    for report, (length, i) in asked.items():
        if length < lengths[report]:
            raise OutputError(i, "length", f"report {report} has fields up to byte {lengths[report]}; "
                              f"expected a length of at least {lengths[report]}, got {length}")
        lengths[report] = length
    if 0 in lengths and len(lengths) > 1:
        raise OutputError(0, "report", "report 0 means the device numbers no reports; it cannot be declared "
                          "beside numbered ones")
    return HidLayout(tuple(fields), lengths, numbered=0 not in lengths)


def _checked(i: int, row: dict, where: str) -> dict[str, object]:
    """One table's keys checked by their specs, defaults filled in."""
    for key in row:
        if key not in KEYS:
            raise OutputError(i, key, unknown_key(key, tuple(KEYS), where))
    spec: dict[str, object] = {}
    for key, declared in KEYS.items():
        if key not in row:
            if declared.default is REQUIRED:
                raise OutputError(i, None, f"missing {key!r}; every output field needs control, byte, width, range")
            spec[key] = declared.default
            continue
        try:
            spec[key] = declared.field.check(row[key])
        except FieldError as exc:
            raise OutputError(i, key, str(exc)) from None
    return spec
