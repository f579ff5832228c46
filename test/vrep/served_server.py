"""A remote API server (rob1a:// or ZMTP) over a P3-DX model, served from a thread for one test."""

from __future__ import annotations

import threading
import time
from typing import Any, Callable

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink


class ServedInThread:
    """``make_server(handler, log)`` over a P3-DX model on ``basic``, served from a thread
    until :meth:`close`; ``log`` collects what the server logs."""

    def __init__(self, make_server: Callable[[RemoteApiHandler, Callable[[str], None]], Any], *, seed: int) -> None:
        self.model = ObjectModel(SimulationLink("p3dx", "basic", seed=seed))
        self.log: list[str] = []
        self.server = make_server(RemoteApiHandler(self.model), self.log.append)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.server.serve, kwargs={"until": self._stop.is_set, "poll_ms": 10},
                                        daemon=True)
        self._thread.start()

    def wait_for_line(self, text: str, timeout: float = 30.0) -> None:
        """Until a logged line contains ``text`` (fails after ``timeout`` wall seconds)."""
        deadline = time.monotonic() + timeout
        while not any(text in line for line in self.log):
            assert time.monotonic() < deadline, self.log
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.server.close()
