"""Sinks that are devices: MIDI ports (and the built-in synthesiser)."""
