"""Counted nouns in what the rig tells its user: "1 device", "2 devices", "0 markers"."""
from __future__ import annotations


def count(n: int, noun: str, plural: str | None = None) -> str:
    """`n` and the noun, singular for exactly one; `plural` for irregular nouns
    (count(2, "metamorphosis", "metamorphoses")), else the noun plus "s"."""
    return f"{n} {noun if n == 1 else (plural or noun + 's')}"
