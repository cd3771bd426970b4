"""`faces devices`: the listing and the live monitor."""
from __future__ import annotations


from rig.cli import main
from rig.commands.devices import format_event

from repo import ROOT


def test_listing_names_every_kind_of_device(capsys):
    assert main(["devices"]) == 0
    out = capsys.readouterr().out
    for title in ("serial ports", "MIDI input ports", "HID devices", "CAN channels", "device schemes"):
        assert title in out
    assert "sim+summa" in out and "wacom4" in out
    assert "virtual/" in out  # python-can's virtual bus is always there


def test_monitor_prints_events_of_a_simulated_tablet(capsys, tmp_path):
    scenario = tmp_path / "tap.scn"
    scenario.write_text("duration 0.3\ncurve x linear 0:0.5 0.3:0.6\npress button:1 0.1 0.2\n")
    assert main(["devices", "--monitor", f"sim+summa://?scenario={scenario}"]) == 0
    out = capsys.readouterr().out
    assert "monitoring sim+summa://" in out and "until the scenario ends" in out
    assert "connection" in out and "proximity" in out
    lines = [line.split() for line in out.splitlines()[1:]]
    assert ["button:1", "1.0000", "raw=1", "down"] in [line[1:] for line in lines]


def test_monitor_errors_are_one_line(capsys):
    assert main(["devices", "--monitor", "nosuch://x"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown scheme 'nosuch'" in err
    assert main(["devices", "--seconds", "2"]) == 2
    assert "--seconds goes with --monitor" in capsys.readouterr().err


def test_replay_prints_what_the_monitor_saw(capsys, tmp_path):
    scenario = tmp_path / "nod.scn"
    scenario.write_text("duration 0.3\ncurve x linear 0:0.2 0.3:0.4\ncurve y linear 0:0.7 0.3:0.6\n"
                        "press button:2 0.1 0.2\n")
    log = tmp_path / "nod.rawlog"
    url = f"sim+wacom4://?scenario={scenario}&rate=50&log={log}"
    assert main(["devices", "--monitor", url]) == 0
    out = capsys.readouterr().out
    assert "# Wacom UD-1212-R00 V1.4, 15240 x 15240 counts" in out
    live = [line.split()[1:] for line in out.splitlines()[1:] if not line.startswith("#")]
    assert main(["devices", "--replay", str(log)]) == 0
    replayed = [line.split()[1:] for line in capsys.readouterr().out.splitlines()[1:]]
    assert replayed == live and len(live) > 10


def test_replay_of_a_bad_log_is_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.rawlog"
    bad.write_text("# faces raw log 1\n# device summa:///dev/ttyS0\n1.0 xyz\n")
    assert main(["devices", "--replay", str(bad)]) == 2
    assert f"{bad}:3: expected bytes in hex" in capsys.readouterr().err


def test_monitor_watches_several_devices_at_once(capsys, tmp_path):
    scenario = tmp_path / "both.scn"
    scenario.write_text("duration 0.2\ncurve x linear 0:0.3 0.2:0.4\n")
    urls = [f"sim+summa://?scenario={scenario}", f"sim+wacom4://?scenario={scenario}"]
    assert main(["devices", "--monitor", urls[0], "--monitor", urls[1]]) == 0
    out = capsys.readouterr().out
    for url in urls:
        assert f"connection       1.0000  raw=1       status  [{url}]" in out
        assert any(line.split()[1] == "x" and line.endswith(f"[{url}]") for line in out.splitlines()[3:])


def test_monitor_for_a_given_time_even_when_the_scenario_loops(capsys, tmp_path):
    scenario = tmp_path / "sway.scn"
    scenario.write_text("duration 0.2\ncurve x linear 0:0.3 0.2:0.4\n")
    assert main(["devices", "--monitor", f"sim+summa://?scenario={scenario}&loop=1", "--seconds", "1.5"]) == 0
    captured = capsys.readouterr()
    assert "for 1.5 s" in captured.out.splitlines()[0]
    assert "connection" in captured.out and captured.err.endswith(" events\n")


def test_monitor_notes_scenario_controls_the_simulator_does_not_play(capsys):
    mackie = ROOT / "sim" / "scenarios" / "midi_mackie.scn"
    url = f"sim+midi://?scenario={mackie}&profile=generic"
    assert main(["devices", "--monitor", url]) == 0
    notes = [line for line in capsys.readouterr().out.splitlines() if line.startswith(f"# {url}")]
    assert notes == [f"# {url}: the scenario's fader:1, fader:2, touch:1 are not on this device, "
                     "so they are not played (another profile?)"]
    assert main(["devices", "--monitor", url.replace("generic", "mackie")]) == 0
    assert "not played" not in capsys.readouterr().out


def test_listing_names_the_can_channel_python_can_is_configured_for(capsys, monkeypatch):
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    monkeypatch.setenv("CAN_CHANNEL", "sliderbox")
    assert main(["devices"]) == 0
    lines = capsys.readouterr().out.splitlines()
    can_section = lines[lines.index("CAN channels (can://INTERFACE/CHANNEL):") + 1:]
    assert can_section[0].startswith("  virtual/sliderbox  (python-can's configuration")
    assert "  virtual/ANY-NAME  (python-can's in-process virtual bus)" in can_section


def test_listing_names_hid_devices_by_id_and_by_path(monkeypatch):
    import hid

    from rig.commands.devices import hid_devices

    found = [{"vendor_id": 0x046D, "product_id": 0xC626, "manufacturer_string": "3Dconnexion",
              "product_string": "SpaceNavigator", "path": b"/dev/hidraw3"},
             {"vendor_id": 0x1209, "product_id": 0x0001, "path": b""}]
    monkeypatch.setattr(hid, "enumerate", lambda *args: found)
    assert hid_devices() == ["046D:C626  3Dconnexion SpaceNavigator  (hid:///dev/hidraw3)", "1209:0001  (unnamed)"]


def test_ctrl_c_ends_the_monitor_with_its_count(capsys, monkeypatch, tmp_path):
    from rig.commands import devices as command

    scenario = tmp_path / "long.scn"
    scenario.write_text("duration 60\ncurve slider:1 linear 0:0 60:1\n")
    printed = []

    def format_then_interrupt(event, start):
        printed.append(event)
        if len(printed) == 5:
            raise KeyboardInterrupt  # what Ctrl-C does to the monitor's loop
        return format_event(event, start)

    monkeypatch.setattr(command, "format_event", format_then_interrupt)
    assert main(["devices", "--monitor", f"sim+can://?scenario={scenario}"]) == 0
    captured = capsys.readouterr()
    assert len(captured.out.splitlines()) == 2 + 4  # the heading, the description, four events
    assert captured.err == "\n4 events\n"


def test_monitor_shows_what_each_device_dropped_as_it_goes_and_at_the_end(capsys, tmp_path, monkeypatch):
    from rig.commands import devices as command

    monkeypatch.setattr(command, "DROPS_INTERVAL", 0.05)
    scenario = tmp_path / "noisy.scn"
    scenario.write_text("duration 0.6\ncurve x linear 0:0.2 0.6:0.8\nfault noise 0.1 12 7\nfault noise 0.4 12 8\n")
    url = f"sim+summa://?scenario={scenario}"
    assert main(["devices", "--monitor", url]) == 0
    err = capsys.readouterr().err.splitlines()
    notes = [line for line in err if line.startswith(f"# {url}: dropped ")]
    assert len(notes) >= 2  # as the noise came, and the total at the end
    assert err[-1] == notes[-1] and err[-1].endswith(" malformed bytes")
    first, total = (int(note.split("dropped ")[1].split()[0]) for note in (notes[0], notes[-1]))
    assert 0 < first <= total
