"""``hurex-mj identify pma|device``: the paper's identification (sections 3.1, 3.4) on the twin, with reports."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hurex_mj.cli.common import EXIT_OK, Command, field_type, output_path
from hurex_mj.cli.progress import progress_bar
from hurex_mj.core.fields import Choice, Field
from hurex_mj.core.files import writable_folder, write_text
from hurex_mj.identification import device, pma_bench, polyfit, report
from hurex_mj.identification.calibrate import calibrate
from hurex_mj.physics.muscle_laws import MUSCLE_LAWS
from hurex_mj.physics.pneumatic_kernel import EQ10_NAMES

#: Every option, declared once with unit and range (checked by argparse through field_type).
SEED = Field("", 0, 2 ** 32 - 1, "numpy.random.Generator seed", integer=True)
SEEDS = Field("", 1, 20, "repeated identifications, seeds seed .. seed + n - 1", integer=True)
MUSCLE = Choice(tuple(MUSCLE_LAWS))
MODE = Choice(pma_bench.MODES)
DURATION = Field("s", 5.0, 600.0, "back-driving length")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="what", required=True, metavar="WHAT")
    pma = sub.add_parser("pma", help="virtual PMA bench: Table 1, eq 10 with bounds, Fig 3, hysteresis loops")
    pma.add_argument("--muscle", type=field_type(MUSCLE, "a muscle"), default=pma_bench.DEFAULT_MUSCLE,
                     help=f"bench muscle, {MUSCLE.describe()} (default {pma_bench.DEFAULT_MUSCLE})")
    pma.add_argument("--mode", type=field_type(MODE, "a mode"), default="isotonic",
                     help=f"bench protocol, {MODE.describe()} (default isotonic, the paper's)")
    dev = sub.add_parser("device", help="J, B, G of the twin through its realistic sensors (section 3.1)")
    dev.add_argument("--seeds", type=field_type(SEEDS, "an integer"), default=5,
                     help=f"repeats over seeds, {SEEDS.range_text()} (default 5)")
    dev.add_argument("--duration", type=field_type(DURATION, "seconds"), default=device.BACKDRIVE_S,
                     help=f"back-driving length, {DURATION.range_text()} (default {device.BACKDRIVE_S:g})")
    for p, what, writes in ((pma, "pma", "the report, the TOML fragment and the surface and hysteresis plots"),
                            (dev, "device", "the report and the TOML fragment")):
        p.add_argument("--out", type=output_path, default=Path("out/identify") / what,
                       help=f"folder for {writes} (default: out/identify/{what})")
        p.add_argument("--seed", type=field_type(SEED, "an integer"), default=0, help="noise seed (default 0)")


def _pma(args: argparse.Namespace) -> tuple[str, str]:
    cal = calibrate()
    data = pma_bench.run_bench(pma_bench.Protocol(mode=args.mode), muscle=args.muscle, seed=args.seed)
    table = polyfit.r2_table(data.contraction_pct, data.force_n, data.pressure_bar)
    chosen = polyfit.smallest_order(table, 0.997)
    surface = polyfit.fit(data.contraction_pct, data.force_n, data.pressure_bar, 3, 1)
    text = "\n\n".join([
        f"# PMA bench: {args.muscle} muscle, {args.mode}, seed {args.seed}", cal.summary(),
        f"{data.pressure_bar.size} readings (protocol: hurex_mj.identification.pma_bench)",
        "## R^2 (Table 1 layout)", report.r2_markdown(table),
        f"largest |difference| {np.max(np.abs(table - report.PAPER_TABLE1)):.4f}; smallest order with "
        f"R^2 >= 0.997: {'none' if chosen is None else f'({chosen[0]}, {chosen[1]})'} (paper: (3, 1))",
        "## Eq 10 layout (poly31)", report.coefficients_markdown(surface)])
    fitted = surface.as_dict()
    fragment = (f"# The surface identified on the {args.muscle} muscle's bench (poly31, bar = f(contraction %, F N)),\n"
                "# for the feed-forward's model: paste into a scenario to run FF+PID on what was identified.\n"
                "[controller.ff_pid]\neq10_coefficients = ["
                + ", ".join(f"{fitted[name]:.9g}" for name in EQ10_NAMES) + "]\n")
    if args.out is not None:  # None: called from Python without a folder, print only
        report.plot_surface(args.out / "surface.png", data, surface)
        report.plot_loops(args.out / "hysteresis.png", data)
    return text, fragment


def _device(args: argparse.Namespace) -> tuple[str, str]:
    progress = progress_bar("identify device")
    runs = []
    for k in range(args.seeds):
        runs.append(device.identify_device(seed=args.seed + k, duration=args.duration))
        if progress is not None:
            progress((k + 1) / args.seeds)
    mean = [device.Estimate(e.name, e.unit, float(np.mean([r[i].value for r in runs])), e.low, e.high, e.truth)
            for i, e in enumerate(runs[0])]
    nominal = device.nominal_fragment(mean)
    text = "\n\n".join(["# Device identification (section 3.1), realistic sensors",
                        report.device_markdown(runs)])
    fragment = report.toml_fragment(nominal, f"identified by hurex-mj identify device (mean of {args.seeds} seeds): "
                                    + ", ".join(f"{e.name} = {e.value:.4g} {e.unit}" for e in mean))
    return text, fragment


def handle(args: argparse.Namespace) -> int:
    if args.out is not None:
        args.out = writable_folder(args.out, "--out")  # before any work
    text, fragment = (_pma if args.what == "pma" else _device)(args)
    print(text + "\n\n" + fragment)
    if args.out is not None:
        write_text(args.out / f"{args.what}_report.md", text + "\n")
        write_text(args.out / f"{args.what}_nominal.toml", fragment)
    return EXIT_OK


COMMAND = Command("identification as the paper did it: PMA bench surfaces, device J, B, G", add_arguments, handle)
