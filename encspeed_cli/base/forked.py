"""Work in a forked child process that runs beside this one: a second core for a CSV's
parse, or a shield around a library that crashes its process when a write fails (HDF5).

The child starts with this process's memory as it is (nothing to import or pickle on the
way in), never outlives it (Linux kills it with its parent), writes nothing to the
terminal, and reports back through a pipe: the pickled value its work returned, or the
text of its failure. Where ``os.fork`` does not exist the work runs here, when waited for.
"""

from __future__ import annotations

import os
import pickle

#: Largest failure report passed back (bytes).
REPORT_LIMIT = 4096


class ChildFailed(Exception):
    """The child's work raised (``errno`` and ``text`` of its exception) or the child died
    (``text`` empty, ``status`` its wait status)."""

    def __init__(self, errno: int | None, text: str, status: int):
        super().__init__(text or f"the child process ended with status {status}")
        self.errno, self.text, self.status = errno, text, status


class Forked:
    """``work(*args)`` started now in a forked child; :meth:`wait` gives what it returned.

    Parameters
    ----------
    work : callable
        Runs in the child; its return value must pickle.
    *args
        Passed to ``work``; they need not pickle (the child has this process's memory).
    """

    def __init__(self, work, *args):
        self.pid = None
        if not hasattr(os, "fork"):
            self.work, self.args = work, args
            return
        import sys

        sys.stdout.flush()
        sys.stderr.flush()
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:
            _child(read, write, work, args)  # never returns
        os.close(write)
        self.pid, self.pipe = pid, os.fdopen(read, "rb")

    def wait(self):
        """What the work returned.

        Raises
        ------
        ChildFailed
            The work raised, or the child died (a signal, the out-of-memory killer).
        """
        if self.pid is None:
            try:
                return self.work(*self.args)
            except Exception as exc:  # noqa: BLE001 - reported as the child's failure
                raise ChildFailed(getattr(exc, "errno", None), str(exc), 1) from exc
        try:
            with self.pipe:
                report = self.pipe.read()
            _, status = os.waitpid(self.pid, 0)
        except BaseException:  # Ctrl-C: the child goes too
            self.cancel()
            raise
        self.pid = None
        try:
            ok, value = pickle.loads(report)
        except Exception:  # noqa: BLE001 - a child killed part way wrote nothing whole
            ok, value = False, (None, "")
        if status == 0 and ok:
            return value
        raise ChildFailed(*value, status)

    def cancel(self) -> None:
        """End the child now (SIGKILL) and reap it; nothing if it has been waited for."""
        if self.pid is None:
            return
        import signal

        try:
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
        except OSError:
            pass
        self.pid = None
        self.pipe.close()


def _child(read: int, write: int, work, args) -> None:
    """In the child: run the work, report, and end without running this process's exit
    handlers or flushing its buffers."""
    code = 1
    try:
        os.close(read)
        ask_to_die_with_parent()
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        report = pickle.dumps((True, work(*args)))
        code = 0
    except BaseException as exc:  # every failure is reported, and the child ends
        report = pickle.dumps((False, (getattr(exc, "errno", None), str(exc)[:REPORT_LIMIT])))
    try:
        view = memoryview(report)
        while view:
            view = view[os.write(write, view):]
    finally:
        os._exit(code)


def ask_to_die_with_parent() -> None:
    """Ask Linux to kill this process with SIGKILL when its parent ends (elsewhere:
    nothing)."""
    try:
        import ctypes
        import signal

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
