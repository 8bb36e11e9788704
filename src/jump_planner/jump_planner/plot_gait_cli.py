"""``a1-jump plot-gait FILE --out DIR``: PNG plots of a gait file (see :mod:`gait_plots`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from jump_planner.gait_file import GaitFileError, load_gait
from jump_planner.trajopt_settings import TrajoptSettingsError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's options."""
    parser.add_argument("files", type=Path, nargs="+", metavar="FILE", help="gait .npz file(s)")
    parser.add_argument("--out", type=Path, required=True, help="directory for the PNGs")


def run(args: argparse.Namespace) -> int:
    """Load (validating) and plot each file; returns the exit status."""
    from jump_planner.gait_plots import plot_gait  # matplotlib only when plotting

    for path in args.files:
        try:
            gait = load_gait(path)
        except (GaitFileError, TrajoptSettingsError) as error:  # the limits come from the config
            print(f"a1-jump plot-gait: {error}", file=sys.stderr)
            return 1
        for png in plot_gait(gait, args.out):
            print(f"wrote {png}")
    return 0
