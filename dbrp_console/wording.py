"""Small English helpers for what the console says: ``a`` / ``an`` and counted nouns,
so that a line reads ``an apple`` and ``1 problem``, never ``a apple`` or ``1 problems``."""

from __future__ import annotations


def article(word: str) -> str:
    """``word`` with its indefinite article (``an apple``, ``a bowl``, ``a paper-cup``)."""
    return f"{'an' if word[:1].lower() in 'aeiou' and word else 'a'} {word}"


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``1 problem``, ``3 problems`` (``plural`` where adding an s is wrong)."""
    return f"{n} {noun if n == 1 else (plural or noun + 's')}"
