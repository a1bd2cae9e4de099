#!/usr/bin/env bash
# Install the Debian 12 packages that LSys Studio's tests (and its real-time parts) need.
#
# This script is the single source of truth for system packages: `make test` calls it when run as
# root; nothing else should be installed by hand. It is idempotent and fast on a machine that already
# has everything: each package is checked with `dpkg -s` and apt is touched only for missing ones
# (`apt-get update` runs at most once per invocation, and only then).
#
#   jackd2              JACK server (dummy driver in tests: no sound card here) + jack_lsp/jack_connect;
#                       pulls libjack-jackd2-0, which python-rtmidi's JACK API and JACK-Client load.
#   xvfb xauth          virtual X display for the real Qt window in GUI tests
#   xdotool             finds the application's windows and types into them (GUI tests of the real process)
#   libgl1-mesa-dri libegl1 libopengl0
#                       Mesa software OpenGL (vispy / pyqtgraph / Qt under Xvfb)
#   libxkbcommon-x11-0 libxcb-*  the xcb libraries PySide6's "xcb" platform plugin links against
#   libdbus-1-3 libfontconfig1 libasound2 libglib2.0-0
#                       other shared libraries the PySide6 wheels load
#   fluidsynth libfluidsynth3 fluid-soundfont-gm
#                       the built-in synthesiser (libfluidsynth through pyfluidsynth, FluidR3 GM soundfont,
#                       its JACK / PulseAudio / ALSA audio drivers) and offline audio rendering; the
#                       fluidsynth program is the MIDI-port reference in benchmarks/synth.py
#   musescore3          MusicXML checked by a real reader (run with QT_QPA_PLATFORM=offscreen)
#
# Usage: sudo scripts/install-system-deps.sh [--rtmidi-build]
#   --rtmidi-build  also install what building python-rtmidi from source with JACK needs
#                   (only used as a fallback when the PyPI wheel lacks the JACK API; see Makefile).
set -euo pipefail

PACKAGES=(
    jackd2
    xvfb xauth xdotool
    libgl1-mesa-dri libegl1 libopengl0
    libxkbcommon-x11-0 libxcb-cursor0 libxcb-icccm4 libxcb-keysyms1 libxcb-shape0 libxcb-xinerama0
    libxcb-randr0 libxcb-render-util0 libxcb-image0 libxcb-xkb1 libxcb-xfixes0 libx11-xcb1
    libdbus-1-3 libfontconfig1 libasound2 libglib2.0-0
    fluidsynth libfluidsynth3 fluid-soundfont-gm
    musescore3
)
if [[ "${1:-}" == "--rtmidi-build" ]]; then
    PACKAGES+=(libjack-jackd2-dev libasound2-dev pkg-config g++ python3-dev)
fi

if [[ "$(id -u)" -ne 0 ]]; then
    echo "install-system-deps: not root; cannot install system packages." >&2
    echo "  Run as root (or: sudo $0) to install: ${PACKAGES[*]}" >&2
    exit 1
fi

missing=()
for pkg in "${PACKAGES[@]}"; do
    # "install ok installed" is the only state that means usable; half-configured etc. count as missing.
    if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q '^install ok installed$'; then
        missing+=("$pkg")
    fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
    echo "install-system-deps: all ${#PACKAGES[@]} packages already installed"
    exit 0
fi

echo "install-system-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
# jackd2 asks whether to enable real-time limits for the audio group; answer "no" ahead of time.
echo "jackd2 jackd/tweak_rt_limits boolean false" | debconf-set-selections
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "install-system-deps: done"
