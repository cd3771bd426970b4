"""Counts of a dataset's labels, kept per shard in the manifest and summed for the card."""
from __future__ import annotations

from collections import Counter

INTENSITY_BINS = 5     # FACS 0-5 in steps of 1 (the last bin holds 5 too)


def shard_stats(labels: list[dict]) -> dict:
    """Samples, heads, expressions, AU presence and the AU_r histograms of a shard."""
    heads: Counter = Counter()
    expressions: Counter = Counter()
    present: Counter = Counter()
    histograms: dict[str, list[int]] = {}
    for label in labels:
        heads[label["head"]] += 1
        expressions[label["expression"] or "(none)"] += 1
        for column, value in label["aus"].items():
            if column.endswith("_c"):
                present[column[:-2]] += int(value)
            else:
                bins = histograms.setdefault(column[:-2], [0] * INTENSITY_BINS)
                if value > 0:
                    bins[min(int(value), INTENSITY_BINS - 1)] += 1
    return {"samples": len(labels), "heads": dict(heads), "expressions": dict(expressions),
            "present": dict(present), "intensity": histograms}


def merge_stats(parts: list[dict]) -> dict:
    total = {"samples": 0, "heads": Counter(), "expressions": Counter(), "present": Counter(), "intensity": {}}
    for part in parts:
        total["samples"] += part["samples"]
        for key in ("heads", "expressions", "present"):
            total[key].update(part[key])
        for au, bins in part["intensity"].items():
            into = total["intensity"].setdefault(au, [0] * INTENSITY_BINS)
            total["intensity"][au] = [a + b for a, b in zip(into, bins)]
    return total
