"""``rob1a-filter-response``: draw the frequency response of filters to a PNG.

By default it draws the handout's two figures side by side at 10 Hz sampling: moving
averages of order 2 and 10 (fig. 5.1) and first-order IIR filters with b0 = 0.6 and 0.22
(fig. 5.2), each half-power cutoff frequency marked. ``--filters`` draws the given stages
(``ma:N``, ``iir:B0``, ``fir:B0,B1,...``) in one panel instead.

    rob1a-filter-response -o /tmp/response.png
    rob1a-filter-response --fs 20 --filters ma:4 iir:0.3 -o response.png
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import NoReturn, Sequence

from rob1a_filters.chain_spec import parse_chain_spec
from rob1a_filters.errors import FilterConfigError
from rob1a_filters.linear import LinearFilter

__all__ = ["main", "build_figure", "FilterCurve"]

PROG = "rob1a-filter-response"
HANDOUT_PANELS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("Moving average (handout fig. 5.1)", ("ma:2", "ma:10")),
    ("First-order IIR (handout fig. 5.2)", ("iir:0.6", "iir:0.22")),
)


class FilterCurve:
    """One linear filter to draw: its spec text, the filter and its cutoff at ``fs``."""

    def __init__(self, text: str, fs: float) -> None:
        try:
            chain = parse_chain_spec([text]).build()
        except FilterConfigError as exc:
            raise FilterConfigError(f"filter {text!r}: {exc}") from None
        stage = chain.stages[0]
        if not isinstance(stage, LinearFilter):
            raise FilterConfigError(
                f"filter {text!r}: has no frequency response (use ma:, iir: or fir: stages)"
            )
        self.text = text
        self.filter = stage
        self.cutoff_hz = stage.cutoff_frequency(fs)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, no usage block
        self.exit(2, f"{PROG}: error: {message}\n")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description=(__doc__ or "").split("\n\n")[0].split(": ", 1)[-1])
    parser.add_argument(
        "-o", "--output", type=Path, default=Path("filter_response.png"),
        help="PNG file to write (default: %(default)s)",
    )
    parser.add_argument(
        "--fs", type=_positive_float, default=10.0,
        help="sampling frequency in Hz (default: %(default)s, the sonars' rate)",
    )
    parser.add_argument(
        "--filters", nargs="+", metavar="SPEC",
        help="stages to draw in one panel, e.g. ma:2 iir:0.6 fir:0.25,0.5,0.25 "
        "(default: the handout's figures 5.1 and 5.2)",
    )
    parser.add_argument("--db", action="store_true", help="plot the gain in dB instead of |H|")
    parser.add_argument("--points", type=int, default=1000, help="frequencies per curve (default: %(default)s)")
    return parser


def build_figure(
    panels: Sequence[tuple[str, Sequence[FilterCurve]]], fs: float, *, db: bool = False, points: int = 1000
):
    """A matplotlib Figure with one axis per panel, each curve's cutoff marked."""
    import matplotlib

    matplotlib.use("Agg")
    import numpy as np
    from matplotlib.figure import Figure

    freqs = np.linspace(0.0, fs / 2.0, max(points, 2))
    figure = Figure(figsize=(6.5 * len(panels), 4.5), layout="constrained")
    axes = figure.subplots(1, len(panels), squeeze=False)[0]
    half_power = 20 * math.log10(1 / math.sqrt(2)) if db else 1 / math.sqrt(2)
    for ax, (title, curves) in zip(axes, panels):
        for curve in curves:
            gain = np.abs(curve.filter.frequency_response(freqs, fs))
            if db:
                gain = 20 * np.log10(np.maximum(gain, 1e-6))
            (line,) = ax.plot(freqs, gain, label=_label(curve))
            if curve.cutoff_hz is not None:
                at_cutoff = float(np.abs(curve.filter.frequency_response([curve.cutoff_hz], fs)[0]))
                if db:
                    at_cutoff = 20 * math.log10(max(at_cutoff, 1e-6))
                ax.axvline(curve.cutoff_hz, color=line.get_color(), linestyle="--", linewidth=1)
                ax.plot([curve.cutoff_hz], [at_cutoff], "o", color=line.get_color())
                ax.annotate(
                    f"{curve.cutoff_hz:.2f} Hz", (curve.cutoff_hz, at_cutoff),
                    xytext=(6, 8), textcoords="offset points", color=line.get_color(),
                )
        ax.axhline(half_power, color="grey", linestyle=":", linewidth=1, label="half power (unit DC gain)")
        ax.set_title(f"{title}, Fs = {fs:g} Hz")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("gain (dB)" if db else "|H(f)|")
        ax.set_xlim(0.0, fs / 2.0)
        if db:
            ax.set_ylim(max(ax.get_ylim()[0], -40.0), 3.0)
        else:
            ax.set_ylim(0.0, 1.05)
        ax.grid(True, alpha=0.3)
        ax.legend()
    return figure


def _label(curve: FilterCurve) -> str:
    cutoff = "no cutoff below Nyquist" if curve.cutoff_hz is None else f"fc = {curve.cutoff_hz:.2f} Hz"
    return f"{curve.text} ({cutoff})"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``rob1a-filter-response``; returns the exit code."""
    args = _parser().parse_args(argv)
    if args.points < 2:
        print(f"{PROG}: error: --points={args.points}: must be >= 2", file=sys.stderr)
        return 2
    try:
        if args.filters:
            panels = [("Frequency response", [FilterCurve(t, args.fs) for t in args.filters])]
        else:
            panels = [(title, [FilterCurve(t, args.fs) for t in specs]) for title, specs in HANDOUT_PANELS]
    except FilterConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if args.output.suffix.lower() != ".png":
        print(f"{PROG}: error: --output {str(args.output)!r}: must be a .png file", file=sys.stderr)
        return 2
    figure = build_figure(panels, args.fs, db=args.db, points=args.points)
    try:
        figure.savefig(args.output, dpi=110)
    except OSError as exc:
        print(f"{PROG}: error: cannot write {str(args.output)!r}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    for _, curves in panels:
        for curve in curves:
            cutoff = "none below Nyquist" if curve.cutoff_hz is None else f"{curve.cutoff_hz:.3f} Hz"
            print(f"{curve.text:<12} cutoff {cutoff}")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
