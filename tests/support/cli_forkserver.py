"""Run ``lsys-studio`` commands, each in a fresh fork of one interpreter that imported the command line once,
under an address-space cap and a CPU cap: the resource fuzz's 54 runs without 54 interpreter start-ups
(about 1.3 s of CPU each, most of the fuzz's cost).

    python tests/support/cli_forkserver.py AS_BYTES CPU_SECONDS IDLE_SECONDS

It prints one JSON line (its own start-up CPU seconds), then reads JSON requests ``{"args": [...], "cwd": ...,
"stderr": PATH}`` one a line and answers each with ``{"code", "cpu", "wall", "blocked"}``: the exit code
(negative: the signal that ended it), the fork's own CPU seconds (``wait4``'s accounting), and whether it was
killed for making no CPU progress for IDLE_SECONDS (a child blocked on a FIFO, say). There is no wall-clock
bound besides that: on a busy machine a run is judged by the CPU it used, not by how long it waited for one.
Each fork starts from the same state (the server itself never runs a command).
"""

from __future__ import annotations

import json
import os
import resource
import signal
import sys
import time
import traceback


def _cpu_of(pid: int) -> float:
    """A running child's user + system seconds (from /proc; 0 when it is already gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def _child(request: dict, as_bytes: int, cpu_seconds: int, cli) -> None:  # pragma: no cover - the fork
    code = 1
    try:
        resource.setrlimit(resource.RLIMIT_AS, (as_bytes, as_bytes))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_seconds, cpu_seconds + 1))
        os.chdir(request["cwd"])
        err = os.open(request["stderr"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        null = os.open(os.devnull, os.O_RDWR)
        os.dup2(null, 0)
        os.dup2(null, 1)
        os.dup2(err, 2)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        try:
            code = cli.main(request["args"])
        except SystemExit as exc:  # what the interpreter does with sys.exit(...)
            if exc.code is None or isinstance(exc.code, int):
                code = exc.code or 0
            else:
                print(exc.code, file=sys.stderr)
                code = 1
        except BaseException:  # an uncaught exception: the interpreter's traceback and exit 1
            traceback.print_exc()
            code = 1
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except BaseException:
                pass
    finally:
        os._exit(code if isinstance(code, int) else 1)


def _wait(pid: int, idle_seconds: float) -> tuple[int, float, bool]:
    """(exit code or -signal, CPU seconds, killed for no CPU progress) of the fork ``pid``."""
    last_cpu, last_change, blocked = -1.0, time.monotonic(), False
    while True:
        done, status, usage = os.wait4(pid, os.WNOHANG)
        if done:
            code = os.waitstatus_to_exitcode(status)
            return code, usage.ru_utime + usage.ru_stime, blocked
        cpu = _cpu_of(pid)
        now = time.monotonic()
        if cpu != last_cpu:
            last_cpu, last_change = cpu, now
        elif now - last_change > idle_seconds and not blocked:
            blocked = True
            os.kill(pid, signal.SIGKILL)
        time.sleep(0.02)


def main() -> int:
    as_bytes, cpu_seconds, idle_seconds = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    import lsys_studio.cli as cli

    cli.build_parser()  # every command module imported once, here, not in each fork
    usage = resource.getrusage(resource.RUSAGE_SELF)
    print(json.dumps({"startup_cpu": usage.ru_utime + usage.ru_stime}), flush=True)
    for line in sys.stdin:
        request = json.loads(line)
        sys.stdout.flush()
        sys.stderr.flush()
        began = time.monotonic()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the fork
            _child(request, as_bytes, cpu_seconds, cli)
        code, cpu, blocked = _wait(pid, idle_seconds)
        print(json.dumps({"code": code, "cpu": cpu, "wall": time.monotonic() - began, "blocked": blocked}),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
