"""``hurex-mj demo``: the twin open loop under a fixed valve sequence, one PNG (no controller needed)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hurex_mj.analysis.plots import plot_open_loop
from hurex_mj.cli.common import EXIT_OK, Command
from hurex_mj.core.files import writable_folder
from hurex_mj.plant.twin import KneeTwin

#: Open-loop demo: (duration s, flexor duty, extensor duty), applied in order.
DEMO_SEQUENCE = ((1.0, 0.0, 0.0), (1.5, 0.3, -0.3), (1.0, 0.0, 0.0), (3.0, -0.3, 0.3), (1.0, 0.0, 0.0),
                 (1.5, 0.3, -0.3), (1.0, 0.0, 0.0))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default: out/demo)")


def handle(args: argparse.Namespace) -> int:
    writable_folder(args.out, "--out")  # before the run
    twin = KneeTwin()
    twin.reset(knee=0.0, pressures_bar=(2.0, 2.0))
    rows = [(twin.time, twin.knee, *twin.pressures_bar, 0.0, 0.0)]
    with twin.callbacks():
        for seconds, flexor, extensor in DEMO_SEQUENCE:
            for _ in range(int(round(seconds / 0.01))):
                twin.step((flexor, extensor), 0.01)
                rows.append((twin.time, twin.knee, *twin.pressures_bar, flexor, extensor))
    path = plot_open_loop(rows, args.out / "demo.png")
    print(f"open-loop demo: {len(rows) - 1} ticks of 10 ms, final knee {rows[-1][1]:.3f} rad, "
          f"air {1000 * twin.air_used:.2f} g; figure {path}")
    return EXIT_OK


COMMAND = Command("open-loop demo with a fixed valve sequence (writes a PNG)", add_arguments, handle)
