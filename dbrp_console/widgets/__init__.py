"""Textual widgets the console screens share (one job each)."""
