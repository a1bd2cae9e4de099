"""The Ableton Link session LSys Studio joins (the binding: LinkPython-extern, ``import link``).

Chosen over aalink (asyncio-only, GPL-3.0-or-later, a thinner API) for the whole Link 3 API from any thread:
session state, ``beatAtTime``/``timeAtBeat``, start/stop sync, its clock; Unlicense; wheels for CPython 3.9-3.14.
The object is handed to the Conductor (``link=``), which follows it (``--sync link``) or leads it.
"""

from __future__ import annotations

from lsys_studio.errors import MidiPortError
from lsys_studio.timing.tempo import DEFAULT_BPM

try:
    import link as _link
except ImportError as _err:  # the binding is not installed
    _link = None
    _IMPORT_PROBLEM = str(_err)

__all__ = ["open_link"]


def open_link(bpm: float = float(DEFAULT_BPM), *, start_stop: bool = True, enabled: bool = True):
    """A Link session object (``link.Link``) at ``bpm`` with start/stop sync, on the network when ``enabled``
    (``session.enabled`` switches it later); a MidiPortError if the binding is missing."""
    if _link is None:
        raise MidiPortError(f"Ableton Link needs the LinkPython-extern package: {_IMPORT_PROBLEM}")
    session = _link.Link(float(bpm))
    session.startStopSyncEnabled = start_stop
    session.enabled = enabled
    return session
