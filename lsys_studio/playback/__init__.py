"""The Conductor and what it plays through: transport, seek, output buffer, TEvents."""
