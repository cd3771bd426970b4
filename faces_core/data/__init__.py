"""The engine's data files (action table, muscles, expressions, eyes, rigging, the default head)."""
from faces_base.shipped import shipped_path

DATA_DIR = shipped_path("faces_core/data")
