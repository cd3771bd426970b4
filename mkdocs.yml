# The documentation site: `make docs` builds it into site/, `make lint` builds it with
# --strict (a broken link, a missing page or an API reference that does not resolve fails).
site_name: faces-rig
site_description: Hardware-in-the-loop performance rig for muscle-based facial animation (FACES revived)
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - search.suggest
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      toggle: { icon: material/brightness-7, name: Dark mode }
    - scheme: slate
      toggle: { icon: material/brightness-4, name: Light mode }

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # griffe reads the source statically: nothing is imported, so the reference builds
          # without a GL context, numba or any device library.
          paths: [.]
          options:
            allow_inspection: false
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            show_signature_annotations: true
            separate_signature: true

# The navigation is by what users do. A new page goes under the section it belongs to, one
# line each; pages under docs/ not listed here are still built and searchable.
nav:
  - Home: index.md
  - Getting started:
      - Five minutes: getting-started.md
      - Installing: install.md
  - Perform live:
      - The live rig (faces perform): perform.md
      - Face trackers: face-trackers.md
      - "Live Link out (Unreal, MetaHumans)": livelink-out.md
      - How a show is built: show.md
      - Motor faders that follow the face: motor-faders.md
      - "Low latency (--latency low)": latency.md
  - Record and edit takes:
      - Takes: takes.md
      - Overdub: overdub.md
  - Digitise and build heads:
      - Heads: heads.md
      - The realistic head: realistic-head.md
      - Digitising photographs: digitising.md
      - Fitting a head to the points: head-fit.md
      - Importing a face: import-face.md
      - Construct and Modify: conformation.md
  - The studio:
      - The studio: studio.md
      - What the studio refuses: studio-security.md
  - Export:
      - Exports (glTF, USD, named shapes): export.md
      - Avatars, VSeeFace and MetaHumans: avatars.md
  - Render farm and datasets: farm.md
  - Benchmarks:
      - Benchmarks: benchmarks.md
      - Engine speed: engine-speed.md
      - Scaling: scaling.md
      - Expressions scored by a classifier: expressions-scored.md
  - Devices and simulators:
      - The device interface: devices.md
      - Controllers by URL: controllers.md
      - MIDI, HID and CAN: midi-hid-can.md
      - Simulators: simulators.md
      - Control names under each profile: control-names.md
  - The engine:
      - Action units, eyes, creases: engine.md
      - Expressions: expressions.md
      - Muscles and rigging: muscles.md
      - Animation in Python: animation.md
      - Rendering: rendering.md
  - Formats:
      - Scripts: reference/scripts.md
      - Mapping files: reference/mapping-files.md
      - Take folders: reference/takes.md
      - Head files: reference/head-files.md
      - Scenario files: reference/scenarios.md
      - Defaults files: reference/defaults-files.md
  - API reference:
      - api/index.md
      - faces_base: api/faces_base.md
      - faces_core: api/faces_core.md
      - devices: api/devices.md
      - sim: api/sim.md
      - rig: api/rig.md
  - Contributing: contributing.md

# A page left out of the nav, a link to a missing page or anchor: warnings, so --strict fails.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
