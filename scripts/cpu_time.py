"""Run a command and report its wall time and the CPU time of it and all its descendants.

``/usr/bin/time`` misses worker processes that a process pool's server reaps (they are not the
command's waited-for children), so this samples ``/proc`` every half second instead (Linux only; up
to half a second of CPU per process may be missed at its end).  Usage::

    python scripts/cpu_time.py shapeparam demo airfoil-opt --quick --out /tmp/q

Prints one line to stderr: exit status, wall seconds, CPU seconds, processes, load average.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time


def _table() -> dict[int, tuple[int, float]]:
    """pid -> (parent pid, user + system CPU seconds) of every process."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[int(entry)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / tick)
    return out


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    proc = subprocess.Popen(argv)
    cpu: dict[int, float] = {}
    t0 = time.perf_counter()
    while proc.poll() is None:
        table = _table()
        tree = {proc.pid}
        grew = True
        while grew:
            grew = False
            for pid, (ppid, _) in table.items():
                if ppid in tree and pid not in tree:
                    tree.add(pid)
                    grew = True
        for pid in tree & table.keys():
            cpu[pid] = max(cpu.get(pid, 0.0), table[pid][1])
        time.sleep(0.5)
    wall = time.perf_counter() - t0
    print(
        f"exit {proc.returncode}; wall {wall:.0f} s; cpu {sum(cpu.values()):.0f} s over "
        f"{len(cpu)} processes; load average {os.getloadavg()[0]:.1f}",
        file=sys.stderr,
    )
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
