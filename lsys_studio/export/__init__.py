"""Export: a Performance written as a Standard MIDI File, MusicXML (after pure notation passes) and WAV
(through FluidSynth). Every writer replaces an existing file only once the new one is complete."""

from lsys_studio.export.atomic import atomic_path, atomic_write
from lsys_studio.export.audio import AudioExportError, MissingSynthesizerError, render_midi_file, render_wav
from lsys_studio.export.midifile import DEFAULT_PPQ, to_midifile, write_midi
from lsys_studio.export.musicxml import to_music21, write_musicxml
from lsys_studio.export.notation import DEFAULT_GRID, Grid, NotatedScore, notate

__all__ = [
    "atomic_path", "atomic_write",
    "AudioExportError", "MissingSynthesizerError", "render_midi_file", "render_wav",
    "DEFAULT_PPQ", "to_midifile", "write_midi",
    "to_music21", "write_musicxml",
    "DEFAULT_GRID", "Grid", "NotatedScore", "notate",
]
