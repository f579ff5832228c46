"""A real headless Chromium for the view's tests (Debian's ``chromium``, driven by playwright)."""

from __future__ import annotations

import io
import os
import subprocess
import threading
import time
from contextlib import contextmanager
from typing import Iterator

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


@contextmanager
def chromium() -> Iterator[object]:
    """A launched browser; the test is skipped when Debian's chromium is not installed
    (.ci/run installs it)."""
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} not installed (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            yield browser
        finally:
            browser.close()


def open_view(browser, url: str, width: int = 1100, height: int = 700):
    """A page on the view; page errors are collected in ``page.view_errors``."""
    page = browser.new_page(viewport={"width": width, "height": height})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.view_errors = errors  # type: ignore[attr-defined]
    page.goto(url)
    return page


def canvas_pixels(page) -> np.ndarray:
    """The canvas as the user sees it: an RGB array (rows, columns, 3)."""
    from PIL import Image

    png = page.locator("#view").screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def changed_pixels(a: np.ndarray, b: np.ndarray) -> int:
    """How many pixels differ visibly between two canvas screenshots."""
    return int((np.abs(a - b).sum(axis=2) > 40).sum())


def drawn_robot(page) -> dict:
    """Where the page last drew the robot: pose (m) and screen position (px)."""
    return page.evaluate("window.rob1aView.drawn")


def marks_panel(page) -> dict[str, str]:
    """The marks panel's rows: key (wp1.., total, score) -> the number shown."""
    return page.evaluate("""() => Object.fromEntries([...document.querySelectorAll('#marks tr[data-key]')]
        .map(tr => [tr.dataset.key, tr.querySelector('td.num').textContent]))""")


class LineReader:
    """Collects a child's stdout lines in a thread (so a test can wait for one)."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc: subprocess.Popen) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, needle: str, timeout: float) -> str:
        """The first line containing ``needle``; fails after ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in self.lines:
                if needle in line:
                    return line
            time.sleep(0.05)
        raise AssertionError(f"no line with {needle!r} within {timeout} s; got {self.lines}")


def url_in(line: str) -> str:
    """The http URL in a line the view printed."""
    return next(word for word in line.split() if word.startswith("http://"))
