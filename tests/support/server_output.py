"""The output of a started server process, shared by the pytest suites.

Used by tests/python/conftest.py and tests/hostile/conftest.py (each puts
this folder on sys.path). A server prints "listening on ADDRESS" once it
accepts connections (HOST:PORT, or unix:PATH).
"""
import re
import threading

# HOST:PORT or unix:PATH, before the rest of the line ("..., insecure, ...").
_LISTENING = re.compile(r"listening on (unix:[^\s,]+|\S+:\d+)")


class ServerOutput:
    """Reads `process`'s stdout (text, stderr merged) on a thread into `lines`."""

    def __init__(self, process):
        self.lines = []
        self._listening = threading.Event()
        self._target = None
        self._thread = threading.Thread(target=self._read, args=(process,), daemon=True)
        self._thread.start()

    def _read(self, process):
        for line in process.stdout:
            self.lines.append(line)
            match = _LISTENING.search(line)
            if match and self._target is None:
                self._target = match.group(1)
                self._listening.set()
        self._listening.set()  # the process ended

    def wait_listening(self, timeout):
        """The address the server printed, or None if it ended or `timeout` s passed first."""
        self._listening.wait(timeout)
        return self._target

    def text(self):
        return "".join(self.lines)

    def join(self, timeout=5):
        """Waits for the output to end (after the process exits)."""
        self._thread.join(timeout=timeout)
