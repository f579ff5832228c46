"""The view in a real headless Chromium on a real run: ``rob1a run --view`` in realtime,
then ``rob1a view`` on that run's bag.

What is asserted is what a user sees: the robot moves on the canvas, its four cones are
drawn, the marks panel shows the sim's marks, the replay plays, pauses and seeks.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest

from view_browser import LineReader, canvas_pixels, changed_pixels, chromium, drawn_robot, marks_panel, open_view, url_in

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROB1A = [sys.executable, "-m", "rob1a_bringup.cli"]


@pytest.fixture(scope="module")
def browser():
    with chromium() as b:
        yield b


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """``rob1a run --scene lite1 --scenario lite --view --mode realtime`` (x3), running."""
    out = tmp_path_factory.mktemp("view") / "run"
    proc = subprocess.Popen([*ROB1A, "run", "--scene", "lite1", "--scenario", "lite", "--view", "--mode", "realtime",
                             "--rtf", "3", "--view-port", "0", "--quiet", "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    reader = LineReader(proc)
    try:
        url = url_in(reader.wait_for("live view: http://", timeout=90))
        yield url, proc, out, reader
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()


def test_live_view_shows_the_robot_driving_its_cones_and_the_sims_marks(browser, live_run):
    url, proc, out, reader = live_run
    page = open_view(browser, url)
    page.wait_for_function("() => { const f = window.rob1aView.frame; return f && f.pose && f.sim_time > 3"
                           " && window.rob1aView.drawn; }", timeout=60_000)
    assert page.text_content("#conn") == "live"
    assert page.text_content("#scene-name") == "lite1 (rob1a)"
    assert page.evaluate("window.rob1aView.scene.robot.sonars.length") == 4
    before, first = canvas_pixels(page), drawn_robot(page)
    time.sleep(1.5)
    after, second = canvas_pixels(page), drawn_robot(page)
    moved_px = math.hypot(second["px"] - first["px"], second["py"] - first["py"])
    assert moved_px > 3, (first, second)
    assert changed_pixels(before, after) > 50
    # The sonar panel has the four sonars; the log shows what the controller does.
    assert set(page.evaluate("Object.keys(window.rob1aView.frame.sonars)")) == {"front", "back", "left", "right"}
    assert "control:" in page.text_content("#log")
    # The lite scenario's task 0 is a repeat (the summary's word): the line says so, with its round.
    assert page.text_content("#task").startswith("0 corners (repeat), round "), page.text_content("#task")

    # The run ends; the page keeps its last frame: the marks it shows are the sim's final marks.
    assert proc.wait(timeout=180) == 0, "\n".join(reader.lines[-20:])
    page.wait_for_function("() => (document.querySelector('#marks [data-key=score]') || {}).textContent"
                           "?.includes('final')", timeout=20_000)
    summary = json.loads((out / "summary.json").read_text())
    shown = marks_panel(page)
    assert {k: v for k, v in shown.items() if k.startswith("wp")} == {
        k: f"{v:.2f}" for k, v in summary["marks"].items()}
    assert shown["score"] == f"{summary['score']:.2f} / {summary['points']:g} (final)"
    assert page.view_errors == []


def test_replay_of_the_runs_bag_plays_pauses_and_seeks(browser, live_run):
    _, proc, out, _ = live_run
    proc.wait(timeout=180)
    summary = json.loads((out / "summary.json").read_text())
    viewer = subprocess.Popen([*ROB1A, "view", str(out / "bag"), "--port", "0"], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    reader = LineReader(viewer)
    try:
        page = open_view(browser, url_in(reader.wait_for("http://", timeout=60)))
        page.wait_for_function("() => window.rob1aView.frame && window.rob1aView.frame.replay"
                               " && window.rob1aView.drawn", timeout=30_000)
        assert page.is_visible("#bar") and page.text_content("#conn") == "replay"
        assert page.text_content("#scene-name") == "lite1 (rob1a)"   # from the bag's sim/scene
        page.select_option("#speed", "2")
        page.wait_for_function("() => window.rob1aView.frame.replay.speed === 2"
                               " && window.rob1aView.frame.replay.position > 4", timeout=20_000)
        before, first = canvas_pixels(page), drawn_robot(page)
        time.sleep(0.7)
        after, second = canvas_pixels(page), drawn_robot(page)
        assert math.hypot(second["px"] - first["px"], second["py"] - first["py"]) > 3
        assert changed_pixels(before, after) > 50

        page.click("#play")   # pause
        page.wait_for_function("() => !window.rob1aView.frame.replay.playing", timeout=5_000)
        held = page.evaluate("window.rob1aView.frame.replay.position")
        time.sleep(0.5)
        assert page.evaluate("window.rob1aView.frame.replay.position") == held
        assert page.text_content("#play") == "Play"

        duration = page.evaluate("window.rob1aView.frame.replay.duration")
        page.fill("#slider", str(duration))   # drag the time slider to the end
        page.wait_for_function("() => (document.querySelector('#marks [data-key=score]') || {}).textContent"
                               "?.includes('final')", timeout=10_000)
        shown = marks_panel(page)
        assert {k: v for k, v in shown.items() if k.startswith("wp")} == {
            k: f"{v:.2f}" for k, v in summary["marks"].items()}
        end = page.evaluate("window.rob1aView.frame.pose")
        assert math.hypot(end["x"] - summary["bag"]["end"]["x"], end["y"] - summary["bag"]["end"]["y"]) < 0.05

        page.fill("#slider", "1")   # and back to the start: the trail starts afresh
        page.wait_for_function("() => window.rob1aView.frame.replay.position < 2 && window.rob1aView.trail.length < 50",
                               timeout=10_000)
        assert page.view_errors == []
    finally:
        viewer.send_signal(signal.SIGINT)
        assert viewer.wait(timeout=20) == 0
