"""Counted nouns in messages: "1 request", "3 requests"."""

from __future__ import annotations


def count(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless ``n`` is 1 (regular English plurals: add 's')."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"
