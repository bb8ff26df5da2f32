"""Operator keys from stdin for the live loop (cbreak on a terminal, bytes from a pipe)."""

from __future__ import annotations

import os
import queue
import sys
import threading


class KeyReader:
    """Operator keys from a file descriptor (stdin) in a thread: cbreak mode on a terminal (one
    key, no Enter needed), bytes as they come from a pipe. ``keys`` is a queue of characters."""

    def __init__(self, fd: int | None = None):
        self.fd = sys.stdin.fileno() if fd is None else fd
        self.keys: queue.SimpleQueue[str] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._saved = None
        self._thread = threading.Thread(target=self._run, name="footteleop-keys", daemon=True)

    def start(self) -> "KeyReader":
        if os.isatty(self.fd):
            import termios
            import tty

            self._saved = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd)          # ISIG stays on: Ctrl-C still interrupts
        self._thread.start()
        return self

    def _run(self) -> None:
        import select

        while not self._stop.is_set():
            try:
                r, _, _ = select.select([self.fd], [], [], 0.1)
                if not r:
                    continue
                data = os.read(self.fd, 64)
            except (OSError, ValueError):
                return
            if not data:
                return          # EOF (stdin closed / /dev/null)
            for ch in data.decode("utf-8", "replace"):
                self.keys.put(ch)

    def stop(self) -> None:
        self._stop.set()
        if self._saved is not None:
            import termios

            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None

