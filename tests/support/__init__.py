"""Helpers and fixtures the test packages share (registered as plugins in tests/conftest.py)."""
