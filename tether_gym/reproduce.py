"""Reproduce the seed paper's numbers, quantity by quantity: ``python -m tether_gym.reproduce``.

The command line over :mod:`tether_gym.reproduction` (the computations: one table per section,
*quantity | paper value | this model | note*) and :mod:`tether_gym.figures` (``--figures``:
the paper's Figs. 2-12 as PNGs).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from tether_gym.figures import write_figures
from tether_gym.reproduction import EQUATIONS, SECTIONS, Section, compute_all, render

__all__ = ["EQUATIONS", "SECTIONS", "Section", "build_parser", "compute_all", "main", "render"]


class _StderrProgress:
    """Progress of the long runs on stderr.

    On a terminal: one line ``[label]  42%   1.3 s`` rewritten in place (at most 10 times a
    second); otherwise (a pipe or a file) one line per run when it finishes.
    """

    def __init__(self, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.label = None
        self.t0 = self.shown = 0.0
        self.finished = False

    def __call__(self, label: str, fraction: float) -> None:
        now = time.perf_counter()
        if label != self.label:
            self.label, self.t0, self.shown, self.finished = label, now, 0.0, False
        if self.finished:
            return
        done = self.finished = fraction >= 1.0
        if self.tty and (done or now - self.shown >= 0.1):
            self.shown = now
            pct = int(100 * min(max(fraction, 0.0), 1.0))
            end = "\n" if done else ""
            self.stream.write(f"\r[{label}] {pct:3d}% {now - self.t0:6.1f} s{end}")
            self.stream.flush()
        elif done and not self.tty:
            self.stream.write(f"[{label}] done in {now - self.t0:.1f} s\n")
            self.stream.flush()


def _parse_sections(text: str) -> list[str]:
    keys = [k.strip() for k in text.split(",") if k.strip()]
    unknown = [k for k in keys if k not in SECTIONS]
    if unknown or not keys:
        raise argparse.ArgumentTypeError(
            f"unknown sections {unknown or text!r}; choose from {','.join(SECTIONS)}")
    return keys


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m tether_gym.reproduce",
        description="Print the seed paper's numbers next to this model's, quantity by quantity "
        "(columns: quantity | paper value | this model | note).",
        epilog="sections: " + ", ".join(SECTIONS),
    )
    parser.add_argument("--equations", choices=sorted(EQUATIONS), default="corrected",
                        help="equation set: the Lagrangian's ('corrected', default) or Eq. 12 / "
                        "Appendix A exactly as printed ('paper')")
    parser.add_argument("--reference", action="store_true",
                        help="use the scipy reference propagator (DOP853, rtol 1e-13) instead of "
                        "the fast compiled one (much slower)")
    parser.add_argument("--sections", type=_parse_sections, default=list(SECTIONS),
                        help="comma-separated subset of: " + ",".join(SECTIONS) + " (default all)")
    parser.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    parser.add_argument("--figures", metavar="OUTDIR", default=None,
                        help="instead of the table, write the paper's Figs. 2-12 as PNGs "
                        "(fig02.png ... fig12.png) to OUTDIR with the chosen --equations "
                        "(fast propagator; needs matplotlib: pip install -e \".[plots]\")")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    start = time.perf_counter()
    if args.figures is not None:
        if args.reference:
            parser.error("--figures always uses the fast propagator; drop --reference")
        for path in write_figures(args.figures, equations=args.equations):
            print(path)
        print(f"figures written in {time.perf_counter() - start:.1f} s")
        return 0
    progress = None if args.quiet else _StderrProgress()
    sections = compute_all(args.equations, args.reference, progress, args.sections)
    print(render(sections, args.equations, args.reference))
    print(f"computed in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
