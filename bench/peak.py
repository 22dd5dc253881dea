"""A command's wall time and peak memory, for `make bench` and the hostile-input tests."""

import subprocess
import tempfile
import time


def run_peak(args, cwd=None):
    """Run ``args``; its exit code, wall time (s), peak resident memory (MB) and stderr.

    The peak is the child's own ``VmHWM`` (/proc), polled every 5 ms while it runs:
    ``ru_maxrss`` from ``wait4`` would report the caller's size instead, because the child
    starts as a copy of it (fork or vfork) before it executes the command.
    """
    with tempfile.TemporaryFile("w+") as errors:
        t = time.perf_counter()
        proc = subprocess.Popen(args, cwd=cwd, stdout=subprocess.DEVNULL, stderr=errors)
        peak = 0.0
        while proc.poll() is None:
            try:
                with open(f"/proc/{proc.pid}/status") as f:
                    for line in f:
                        if line.startswith("VmHWM:"):
                            peak = max(peak, int(line.split()[1]) / 1024.0)
            except OSError:
                pass
            time.sleep(0.005)
        wall = time.perf_counter() - t
        errors.seek(0)
        return proc.returncode, wall, peak, errors.read()
