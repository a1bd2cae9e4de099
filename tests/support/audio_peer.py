"""A separate JACK process that records audio ports, each cycle stamped on this machine's monotonic clock
(JACK's own time of the cycle's first frame).

    python audio_peer.py record NAME OUT.npy PORT...   # prints "ready" once connected; records until
                                                       # stdin closes; writes OUT.npy; prints JSON

OUT.npy holds an ``(n, channels)`` float32 array, one row a frame; the JSON gives ``start_ns`` (the
monotonic time of frame 0), the frame rate and ``stamps``: (frame index, cycle-start ns) of every cycle.
The tests import it as ``from support import audio_peer`` (benchmarks/synth.py loads it by path) and use
:func:`recorder` and :func:`onsets`.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def _jack_clock(client):
    """``cycle_start_ns()``: the monotonic ns of the current cycle's first frame, from JACK's own cycle
    time (its DLL, so a process callback that runs late does not move it); JACK's clock is the monotonic
    clock less a constant, measured here."""
    import ctypes

    import jack

    lib = ctypes.CDLL("libjack.so.0")
    lib.jack_get_time.restype = ctypes.c_uint64
    lib.jack_frames_to_time.restype = ctypes.c_uint64
    lib.jack_frames_to_time.argtypes = [ctypes.c_void_p, ctypes.c_uint32]
    ptr = int(jack._ffi.cast("uintptr_t", client._ptr))
    best = None
    for _ in range(50):
        a = time.monotonic_ns()
        j = lib.jack_get_time()
        b = time.monotonic_ns()
        if best is None or b - a < best[0]:
            best = (b - a, (a + b) // 2 - j * 1000)
    offset = best[1]

    def cycle_start_ns() -> int:
        return lib.jack_frames_to_time(ptr, client.last_frame_time) * 1000 + offset

    return cycle_start_ns


def record(name: str, out: str, sources: list[str]) -> None:
    import jack

    client = jack.Client(name, no_start_server=True)
    ports = [client.inports.register(f"in_{i}") for i in range(len(sources))]
    cycle_start_ns = _jack_clock(client)
    blocks: list[np.ndarray] = []
    stamps: list[tuple[int, int]] = []
    count = [0]

    @client.set_process_callback
    def process(frames: int) -> None:
        start = cycle_start_ns()
        stamps.append((count[0], start))
        blocks.append(np.stack([p.get_array() for p in ports], axis=1).copy())
        count[0] += frames

    client.activate()
    for port, source in zip(ports, sources, strict=True):
        client.connect(source, port)
    print("ready", flush=True)
    sys.stdin.read()
    client.deactivate()
    data = np.concatenate(blocks) if blocks else np.zeros((0, len(ports)), np.float32)
    np.save(out, data.astype(np.float32))
    print(json.dumps({"rate": client.samplerate, "cycles": len(stamps), "stamps": stamps,
                      "start_ns": stamps[0][1] if stamps else 0}), flush=True)
    client.close()


class Recording:
    """What the recorder heard: ``audio`` (frames x channels), ``rate`` and monotonic ns of every frame."""

    def __init__(self, audio: np.ndarray, info: dict) -> None:
        self.audio = audio
        self.rate = info["rate"]
        self.info = info
        stamps = info["stamps"]
        self._frames = np.array([f for f, _ in stamps], dtype=np.int64)
        self._ns = np.array([t for _, t in stamps], dtype=np.int64)

    def ns_of_frame(self, frame: int | np.ndarray) -> np.ndarray:
        """Monotonic ns of frame(s), from the nearest cycle stamp at or before it."""
        frame = np.asarray(frame)
        i = np.clip(np.searchsorted(self._frames, frame, side="right") - 1, 0, len(self._frames) - 1)
        return self._ns[i] + (frame - self._frames[i]) * 1e9 / self.rate

    def frame_of_ns(self, t_ns: int) -> int:
        i = max(0, int(np.searchsorted(self._ns, t_ns, side="right")) - 1)
        return int(self._frames[i] + (t_ns - self._ns[i]) * self.rate / 1e9)

    def mono(self) -> np.ndarray:
        return self.audio.mean(axis=1) if self.audio.ndim == 2 else self.audio

    def rms_after(self, t_ns: int, seconds: float) -> float:
        """RMS level (linear) of the window starting at ``t_ns`` lasting ``seconds``."""
        a = self.frame_of_ns(t_ns)
        chunk = self.mono()[a:a + int(seconds * self.rate)]
        return float(np.sqrt(np.mean(chunk ** 2))) if len(chunk) else 0.0


class recorder:  # noqa: N801 - a context manager, like contextlib's
    """``with recorder(ports, out_dir) as rec: ...`` then ``rec.result`` is a :class:`Recording`."""

    def __init__(self, ports: list[str], out_dir: Path, name: str = "lsys-test-recorder") -> None:
        self.ports, self.path, self.name = ports, Path(out_dir) / f"{name}.npy", name
        self.result: Recording | None = None

    def __enter__(self) -> recorder:
        self.proc = subprocess.Popen([sys.executable, __file__, "record", self.name, str(self.path), *self.ports],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline().strip()
        if line != "ready":
            self.proc.kill()
            raise RuntimeError(f"audio recorder did not start: {line!r}")
        return self

    def __exit__(self, *exc) -> None:
        out, _ = self.proc.communicate("", timeout=60)
        info = json.loads(out.strip().splitlines()[-1])
        self.result = Recording(np.load(self.path), info)


def onsets(rec: Recording, expected_ns: list[int], window_s: float = 0.03, floor: float = 1e-3,
           bin_frames: int = 12) -> list[float | None]:
    """For each expected note time, the delay (s) of the audio onset from it, or None if nothing starts.

    The envelope is the peak level per ``bin_frames`` (0.25 ms at 48 kHz); inside ``t +- window_s`` the
    steepest 1 ms rise is the attack, and the onset is where that rise first passes 20 % of the way from
    the level just before it (a previous note's tail) to the level just after.
    """
    x = np.abs(rec.mono())
    n = len(x) // bin_frames
    env = x[:n * bin_frames].reshape(n, bin_frames).max(axis=1)
    per_ms = max(1, round(rec.rate / 1000 / bin_frames))
    out: list[float | None] = []
    for t in expected_ns:
        a = rec.frame_of_ns(int(t - window_s * 1e9)) // bin_frames
        b = rec.frame_of_ns(int(t + window_s * 1e9)) // bin_frames
        if a < 2 * per_ms or b + 4 * per_ms > n:
            out.append(None)
            continue
        rise = env[a + per_ms:b + per_ms] - env[a:b]
        k = a + int(np.argmax(rise))
        before = float(env[k - 2 * per_ms:k + 1].min())
        after = float(env[k:k + 4 * per_ms].max())
        if after - before < floor:
            out.append(None)
            continue
        level = before + 0.2 * (after - before)
        i = k - 2 * per_ms + int(np.argmax(env[k - 2 * per_ms:k + 4 * per_ms] >= level))
        out.append(float((rec.ns_of_frame(i * bin_frames) - t) / 1e9))
    return out


if __name__ == "__main__":
    if sys.argv[1] == "record":
        record(sys.argv[2], sys.argv[3], sys.argv[4:])
    else:
        raise SystemExit(f"unknown command {sys.argv[1]!r}")
