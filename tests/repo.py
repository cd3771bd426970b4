"""Where the repository's own folders are, for tests that read its configs, scenarios and docs."""
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
