"""rob1a-filter-response: the frequency-response figure and its command line."""

from __future__ import annotations

import subprocess
import sys

import pytest

from rob1a_filters.response_plot import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_default_figure_is_the_handouts(tmp_path, capsys):
    out = tmp_path / "response.png"
    assert main(["-o", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG_MAGIC and out.stat().st_size > 20_000
    printed = capsys.readouterr().out
    assert "ma:2         cutoff 1.553 Hz" in printed
    assert "ma:10        cutoff 0.404 Hz" in printed
    assert "iir:0.6      cutoff 1.573 Hz" in printed
    assert "iir:0.22     cutoff 0.397 Hz" in printed


def test_chosen_filters_and_rate(tmp_path, capsys):
    out = tmp_path / "mine.png"
    assert main(["--fs", "20", "--filters", "ma:2", "fir:0.25,0.5,0.25", "ma:0", "--db", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "ma:2         cutoff 3.105 Hz" in printed  # twice the 10 Hz value
    assert "ma:0         cutoff none below Nyquist" in printed
    assert out.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--fs", "0"], "argument --fs: '0' must be a finite number > 0"),
        (["--fs", "fast"], "argument --fs: 'fast' is not a number"),
        (["--filters", "median:3"], "filter 'median:3': has no frequency response"),
        (["--filters", "iir:2"], "filter 'iir:2': chain spec ['iir:2'] item 'iir:2': first-order IIR b0=2.0: must be in ]0, 1]"),
        (["--filters", "ma:2", "-o", "/nonexistent-dir/x.png"], "cannot write '/nonexistent-dir/x.png'"),
        (["-o", "x.jpg"], "--output 'x.jpg': must be a .png file"),
        (["--colour", "red"], "unrecognized arguments: --colour red"),
    ],
)
def test_bad_input_one_line_exit_2(args, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(args)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("rob1a-filter-response: error: ")
    assert message in lines[0]
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_bad_input_as_a_process_no_traceback():
    result = subprocess.run(
        [sys.executable, "-m", "rob1a_filters.response_plot", "--filters", "ma:-1"],
        capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "rob1a-filter-response: error: filter 'ma:-1': chain spec ['ma:-1'] item 'ma:-1': "
        "moving average order=-1: must be an integer >= 0"
    ]
    assert "Traceback" not in result.stderr
