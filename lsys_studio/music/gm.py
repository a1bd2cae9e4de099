"""General MIDI: the 128 program names and, for each, the music21 instrument that notates it.

One table, indexed by the program byte 0–127 (GM numbers are this plus one). Notation programs need an
instrument on every part (MuseScore complains otherwise), so each program maps to a music21 class.
"""

from __future__ import annotations

import re

__all__ = ["GM_PROGRAMS", "GM_FAMILIES", "GM_DRUMS", "program_name", "program_number", "music21_instrument",
           "drum_instrument", "drum_display"]

#: (GM name, music21.instrument class name) by program byte 0–127.
GM_PROGRAMS: tuple[tuple[str, str], ...] = (
    ("Acoustic Grand Piano", "Piano"), ("Bright Acoustic Piano", "Piano"),
    ("Electric Grand Piano", "ElectricPiano"), ("Honky-tonk Piano", "Piano"),
    ("Electric Piano 1", "ElectricPiano"), ("Electric Piano 2", "ElectricPiano"),
    ("Harpsichord", "Harpsichord"), ("Clavinet", "Clavichord"),
    ("Celesta", "Celesta"), ("Glockenspiel", "Glockenspiel"), ("Music Box", "Glockenspiel"),
    ("Vibraphone", "Vibraphone"), ("Marimba", "Marimba"), ("Xylophone", "Xylophone"),
    ("Tubular Bells", "TubularBells"), ("Dulcimer", "Dulcimer"),
    ("Drawbar Organ", "ElectricOrgan"), ("Percussive Organ", "ElectricOrgan"),
    ("Rock Organ", "ElectricOrgan"), ("Church Organ", "PipeOrgan"), ("Reed Organ", "ReedOrgan"),
    ("Accordion", "Accordion"), ("Harmonica", "Harmonica"), ("Tango Accordion", "Accordion"),
    ("Acoustic Guitar (nylon)", "AcousticGuitar"), ("Acoustic Guitar (steel)", "AcousticGuitar"),
    ("Electric Guitar (jazz)", "ElectricGuitar"), ("Electric Guitar (clean)", "ElectricGuitar"),
    ("Electric Guitar (muted)", "ElectricGuitar"), ("Overdriven Guitar", "ElectricGuitar"),
    ("Distortion Guitar", "ElectricGuitar"), ("Guitar Harmonics", "ElectricGuitar"),
    ("Acoustic Bass", "AcousticBass"), ("Electric Bass (finger)", "ElectricBass"),
    ("Electric Bass (pick)", "ElectricBass"), ("Fretless Bass", "FretlessBass"),
    ("Slap Bass 1", "ElectricBass"), ("Slap Bass 2", "ElectricBass"),
    ("Synth Bass 1", "ElectricBass"), ("Synth Bass 2", "ElectricBass"),
    ("Violin", "Violin"), ("Viola", "Viola"), ("Cello", "Violoncello"), ("Contrabass", "Contrabass"),
    ("Tremolo Strings", "StringInstrument"), ("Pizzicato Strings", "StringInstrument"),
    ("Orchestral Harp", "Harp"), ("Timpani", "Timpani"),
    ("String Ensemble 1", "StringInstrument"), ("String Ensemble 2", "StringInstrument"),
    ("Synth Strings 1", "StringInstrument"), ("Synth Strings 2", "StringInstrument"),
    ("Choir Aahs", "Choir"), ("Voice Oohs", "Vocalist"), ("Synth Voice", "Vocalist"),
    ("Orchestra Hit", "Sampler"),
    ("Trumpet", "Trumpet"), ("Trombone", "Trombone"), ("Tuba", "Tuba"), ("Muted Trumpet", "Trumpet"),
    ("French Horn", "Horn"), ("Brass Section", "BrassInstrument"),
    ("Synth Brass 1", "BrassInstrument"), ("Synth Brass 2", "BrassInstrument"),
    ("Soprano Sax", "SopranoSaxophone"), ("Alto Sax", "AltoSaxophone"),
    ("Tenor Sax", "TenorSaxophone"), ("Baritone Sax", "BaritoneSaxophone"),
    ("Oboe", "Oboe"), ("English Horn", "EnglishHorn"), ("Bassoon", "Bassoon"), ("Clarinet", "Clarinet"),
    ("Piccolo", "Piccolo"), ("Flute", "Flute"), ("Recorder", "Recorder"), ("Pan Flute", "PanFlute"),
    ("Blown Bottle", "PanFlute"), ("Shakuhachi", "Shakuhachi"), ("Whistle", "Whistle"),
    ("Ocarina", "Ocarina"),
    ("Lead 1 (square)", "Sampler"), ("Lead 2 (sawtooth)", "Sampler"), ("Lead 3 (calliope)", "Sampler"),
    ("Lead 4 (chiff)", "Sampler"), ("Lead 5 (charang)", "Sampler"), ("Lead 6 (voice)", "Sampler"),
    ("Lead 7 (fifths)", "Sampler"), ("Lead 8 (bass + lead)", "Sampler"),
    ("Pad 1 (new age)", "Sampler"), ("Pad 2 (warm)", "Sampler"), ("Pad 3 (polysynth)", "Sampler"),
    ("Pad 4 (choir)", "Sampler"), ("Pad 5 (bowed)", "Sampler"), ("Pad 6 (metallic)", "Sampler"),
    ("Pad 7 (halo)", "Sampler"), ("Pad 8 (sweep)", "Sampler"),
    ("FX 1 (rain)", "Sampler"), ("FX 2 (soundtrack)", "Sampler"), ("FX 3 (crystal)", "Sampler"),
    ("FX 4 (atmosphere)", "Sampler"), ("FX 5 (brightness)", "Sampler"), ("FX 6 (goblins)", "Sampler"),
    ("FX 7 (echoes)", "Sampler"), ("FX 8 (sci-fi)", "Sampler"),
    ("Sitar", "Sitar"), ("Banjo", "Banjo"), ("Shamisen", "Shamisen"), ("Koto", "Koto"),
    ("Kalimba", "Kalimba"), ("Bagpipe", "Bagpipes"), ("Fiddle", "Violin"), ("Shanai", "Shehnai"),
    ("Tinkle Bell", "Glockenspiel"), ("Agogo", "Agogo"), ("Steel Drums", "SteelDrum"),
    ("Woodblock", "Woodblock"), ("Taiko Drum", "Taiko"), ("Melodic Tom", "TomTom"),
    ("Synth Drum", "Sampler"), ("Reverse Cymbal", "Sampler"),
    ("Guitar Fret Noise", "Sampler"), ("Breath Noise", "Sampler"), ("Seashore", "Sampler"),
    ("Bird Tweet", "Sampler"), ("Telephone Ring", "Sampler"), ("Helicopter", "Sampler"),
    ("Applause", "Sampler"), ("Gunshot", "Sampler"),
)

GM_FAMILIES: tuple[str, ...] = (
    "Piano", "Chromatic Percussion", "Organ", "Guitar", "Bass", "Strings", "Ensemble", "Brass",
    "Reed", "Pipe", "Synth Lead", "Synth Pad", "Synth Effects", "Ethnic", "Percussive", "Sound Effects",
)


#: General-MIDI percussion keys 35–81 on channel 10: (name, staff position, notehead), placed on a
#: five-line percussion staff as common drum-set notation (and MuseScore's default drum set) does.
GM_DRUMS: dict[int, tuple[str, str, str]] = dict(enumerate((
    ("Acoustic Bass Drum", "E4", "normal"), ("Bass Drum 1", "F4", "normal"), ("Side Stick", "C5", "x"),
    ("Acoustic Snare", "C5", "normal"), ("Hand Clap", "B4", "x"), ("Electric Snare", "C5", "normal"),
    ("Low Floor Tom", "G4", "normal"), ("Closed Hi-Hat", "G5", "x"), ("High Floor Tom", "A4", "normal"),
    ("Pedal Hi-Hat", "D4", "x"), ("Low Tom", "B4", "normal"), ("Open Hi-Hat", "G5", "circle-x"),
    ("Low-Mid Tom", "D5", "normal"), ("Hi-Mid Tom", "E5", "normal"), ("Crash Cymbal 1", "A5", "x"),
    ("High Tom", "F5", "normal"), ("Ride Cymbal 1", "F5", "x"), ("Chinese Cymbal", "B5", "x"),
    ("Ride Bell", "F5", "diamond"), ("Tambourine", "E5", "x"), ("Splash Cymbal", "B5", "circle-x"),
    ("Cowbell", "E5", "triangle"), ("Crash Cymbal 2", "B5", "x"), ("Vibraslap", "D5", "x"),
    ("Ride Cymbal 2", "E5", "x"), ("Hi Bongo", "E5", "normal"), ("Low Bongo", "D5", "normal"),
    ("Mute Hi Conga", "C5", "x"), ("Open Hi Conga", "C5", "normal"), ("Low Conga", "A4", "normal"),
    ("High Timbale", "E5", "normal"), ("Low Timbale", "B4", "normal"), ("High Agogo", "D5", "triangle"),
    ("Low Agogo", "B4", "triangle"), ("Cabasa", "F4", "x"), ("Maracas", "E4", "x"),
    ("Short Whistle", "G5", "normal"), ("Long Whistle", "A5", "normal"), ("Short Guiro", "F4", "slash"),
    ("Long Guiro", "E4", "slash"), ("Claves", "D5", "x"), ("Hi Wood Block", "E5", "slash"),
    ("Low Wood Block", "D5", "slash"), ("Mute Cuica", "G4", "x"), ("Open Cuica", "A4", "x"),
    ("Mute Triangle", "A5", "triangle"), ("Open Triangle", "A5", "triangle"),
), start=35))


def drum_display(key: int) -> tuple[str, str]:
    """(staff position, notehead) of a drum key; keys outside 35–81 sit in the middle of the staff."""
    _name, position, head = GM_DRUMS.get(key, ("", "B4", "normal"))
    return position, head


def drum_name(key: int) -> str:
    """GM name of percussion key ``key`` on channel 10 ("Bass Drum 1" for 36); outside 35–81 "Drum N"."""
    entry = GM_DRUMS.get(key)
    return entry[0] if entry else f"Drum {key}"


def _key(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "", name.lower())


_BY_NAME = {_key(name): program for program, (name, _cls) in enumerate(GM_PROGRAMS)}


def program_name(program: int) -> str:
    """GM name of program byte ``program`` (0 -> "Acoustic Grand Piano")."""
    if not 0 <= program <= 127:
        raise ValueError(f"GM program must be in 0..127, not {program}")
    return GM_PROGRAMS[program][0]


def program_number(name: str) -> int:
    """Program byte 0–127 of a GM name; case, spaces and punctuation are ignored ("violin", "Alto_Sax")."""
    try:
        return _BY_NAME[_key(name)]
    except KeyError:
        raise ValueError(f"unknown General MIDI program name {name!r}") from None


def music21_instrument(program: int, channel: int = 1, name: str | None = None):
    """A fresh music21 instrument for GM ``program`` on MIDI ``channel`` (1–16), named ``name`` or the GM
    name. Notation is kept at concert pitch: the instrument's transposition is removed."""
    from music21 import instrument  # lazy: music21 takes about a second to import; only this needs it

    program_name(program)  # validates the range
    gm_name, cls_name = GM_PROGRAMS[program]
    inst = getattr(instrument, cls_name)()
    inst.midiProgram = program
    inst.midiChannel = channel - 1
    inst.instrumentName = gm_name
    inst.partName = name or gm_name
    inst.transposition = None
    return inst


def drum_instrument(channel: int = 10, name: str | None = None):
    """A music21 percussion instrument for a General MIDI drum part (channel 10)."""
    from music21 import instrument  # lazy: music21 takes about a second to import; only this needs it

    inst = instrument.Percussion()
    inst.midiChannel = channel - 1
    inst.midiProgram = 0  # the standard kit
    inst.partName = name or "Drums"
    return inst
