"""Every shipped mapping loads, and every control it names is one its device really emits:
each device is replaced by its simulator (same protocol, same profile) playing a scenario
that moves every control, and the controls seen are compared with the mapping's."""
from __future__ import annotations

from pathlib import Path

import pytest

from devices import open_device
from devices.url import parse_url
from rig.mapping.state import controls_of, load_mapping
from device_support import can_faults_pulled_longer, played

from repo import ROOT

CONFIGS = ROOT / "configs"
#: the mappings (configs/ also holds the ARKit -> FACS table, which is not one)
SHIPPED = sorted(p for p in CONFIGS.glob("*.toml") if "[blendshapes]" not in p.read_text())
DBC = CONFIGS / "sliderbox.dbc"


def everything_moves() -> str:
    lines = ["duration 1.0"]
    for name in ["x", "y"] + [f"slider:{i}" for i in range(1, 9)] + [f"fader:{i}" for i in range(1, 10)]:
        lines.append(f"curve {name} linear 0:0.1 0.5:0.9")
    for axis in ("x", "y", "z", "rx", "ry", "rz"):
        lines.append(f"curve axis:{axis} linear 0:0 0.3:-0.8 0.6:0.8")
    for i in range(1, 10):
        lines.append(f"press touch:{i} 0.05 0.9")
    from devices.arkit import CHANNELS
    from devices.openface import ANGLES, INTENSITY_AUS, PRESENCE_AUS
    for name in CHANNELS:   # face trackers: every ARKit channel, every OpenFace column
        lines.append(f"curve arkit:{name} linear 0:0.1 0.5:0.9")
    for name in [f"openface:{au}_r" for au in INTENSITY_AUS] + [f"openface:{a}" for a in ANGLES]:
        lines.append(f"curve {name} linear 0:0.1 0.5:0.9")
    for au in PRESENCE_AUS:
        lines.append(f"curve openface:{au}_c step 0:0 0.5:1")
    for i in range(1, 9):   # one at a time: the tablet's buttons are a code, not a mask
        lines.append(f"press button:{i} {0.05 + 0.1 * i:.2f} {0.1 + 0.1 * i:.2f}")
    return "\n".join(lines) + "\n"


def simulated(url: str, scenario: Path) -> str:
    parsed = parse_url(url)
    options = {"scenario": str(scenario)}
    if "profile" in parsed.options:
        options["profile"] = str(parsed.options["profile"])
    if parsed.protocol == "can":
        options["dbc"] = str(DBC)
    query = "&".join(f"{k}={v}" for k, v in options.items())
    return f"sim+{parsed.protocol}://?{query}"


def test_the_five_kinds_are_shipped():
    names = {p.name for p in SHIPPED}
    assert {"midi_faders.toml", "mackie.toml", "summagraphics.toml", "spacenavigator.toml",
            "sliderbox.toml"} <= names


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_mapping_controls_are_what_the_device_emits(path, tmp_path):
    mapping = load_mapping(path)
    assert mapping.targets
    if all(parse_url(u).simulated for u in mapping.devices.values()):
        pytest.skip(f"{path.name} already plays simulators (its own test plays them)")
    scenario = tmp_path / "all.scn"
    scenario.write_text(everything_moves())
    wanted: dict[str, set[str]] = {}
    for device, control in controls_of(mapping):
        wanted.setdefault(device, set()).add(control)
    for device, url in mapping.devices.items():
        with open_device(simulated(url, scenario)) as live:
            seen = {e.control for e in played(live, settle=0.2)}
        missing = wanted.get(device, set()) - seen
        assert not missing, f"{path.name}: {device} ({url}) never emitted {sorted(missing)}; it emitted {sorted(seen)}"


def test_a_cable_pulled_on_the_simulated_can_box_eases_to_rest_and_resumes(tmp_path):
    """The CAN simulator's connector pulled mid-move: the mapping holds, eases to rest,
    and follows the slider again once the box is back."""
    from dataclasses import replace

    from rig.mapping.state import MappingState

    path = tmp_path / "box.toml"
    path.write_text('[mapping]\nrest_seconds = 0.1\n[devices]\nbox = "can://virtual/x"\n'
                    '[[control]]\ninput = "box/slider:1"\ntarget = "AU12"\nfilter = "none"\n')
    scenario = can_faults_pulled_longer(tmp_path)     # a silence no stall of the test process hides
    with open_device(f"sim+can://?scenario={scenario}&dbc={DBC}") as live:
        events = [replace(e, device="box") for e in played(live, settle=0.2)]
    gone = next(i for i, e in enumerate(events) if e.control == "connection" and e.value == 0.0)
    back = next(i for i, e in enumerate(events) if i > gone and e.control == "connection" and e.value == 1.0)
    resumed = next(e for e in events[back:] if e.control == "slider:1")
    last = [e for e in events[:gone] if e.control == "slider:1"][-1]
    state = MappingState(load_mapping(path))
    for e in events[:gone + 1]:
        state.feed(e)
    t_gone = events[gone].time
    assert state.values(t_gone)["AU12"] == pytest.approx(last.value)
    assert state.values(t_gone + 0.1)["AU12"] == 0.0
    for e in events[gone + 1:]:
        state.feed(e)
        if e is resumed:
            break
    assert state.values(resumed.time)["AU12"] == pytest.approx(resumed.value) and resumed.value > last.value


#: sources that jitter at rest (trackers, tablets, 6-DoF sensors): their shipped entries ask for a filter
NOISY = ("openface", "livelink", "osc", "summa", "wacom4", "hid")


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_noisy_sources_say_how_they_are_smoothed(path):
    """No filter is the default: every entry of a tracker, tablet or HID sensor says what it wants."""
    import tomllib

    data = tomllib.loads(path.read_text())
    # a device is a URL, or a table with its URL and options (`feedback = true`)
    schemes = {name: parse_url(url["url"] if isinstance(url, dict) else url).protocol
               for name, url in data["devices"].items()}
    rows = [(row["input"].split("/")[0], row) for row in data.get("control", [])]
    rows += [(row["device"], row) for row in data.get("tracker", [])]
    for device, row in rows:
        if schemes[device] in NOISY:
            assert {"filter", "min_cutoff", "beta", "d_cutoff"} & set(row), f"{path.name}: {row}"
