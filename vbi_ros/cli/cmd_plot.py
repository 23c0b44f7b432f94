"""``vbi-ros plot RESULT [-o DIR]``: write PNG figures of a simulation result file.

Reads the ``.npz`` written by ``vbi-ros simulate`` (``docs/npz_format.md``); it never
re-runs the simulation. Each figure is written atomically (temporary file then
``os.replace``) as ``DIR/<name>.png``, per-vehicle figures as ``DIR/<name>_veh<i>.png``;
the paths are printed one per line as they are written. The default ``DIR`` is
``<RESULT stem>_plots`` next to RESULT. Figure names: see ``vbi-ros plot --help``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vbi_ros.errors import OutputError
from vbi_ros.plots import FIGURE_NAMES

DEFAULT_DPI = 150
DEFAULT_MODES = 4


def _figure_list(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in FIGURE_NAMES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown figure name(s) {', '.join(unknown) or repr(text)}; "
            f"choose from {', '.join(FIGURE_NAMES)}"
        )
    return names


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def _dpi(text: str) -> int:
    value = _positive_int(text)
    if not 10 <= value <= 1200:
        raise argparse.ArgumentTypeError(f"{value} is outside 10..1200")
    return value


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``plot`` sub-command."""
    parser = subparsers.add_parser(
        "plot",
        help="write PNG figures of a simulation result file",
        description=(
            "Write PNG figures (matplotlib, Agg) of a result file of 'vbi-ros simulate'. "
            "Figures: " + ", ".join(FIGURE_NAMES) + ". Per-vehicle figures "
            "(vehicle_responses, vehicle_accelerations) give one file per vehicle, "
            "<name>_veh<i>.png."
        ),
    )
    parser.add_argument("result", metavar="RESULT", type=Path,
                        help="result .npz file, or a campaign folder (vbi-ros campaign -o DIR)")
    parser.add_argument(
        "-o",
        "--output-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="directory for the PNG files (default: <RESULT stem>_plots next to RESULT)",
    )
    parser.add_argument(
        "--figures",
        type=_figure_list,
        action="append",
        metavar="NAMES",
        help="comma-separated figure names to write (repeatable; default: all)",
    )
    parser.add_argument(
        "--modes",
        type=_positive_int,
        default=DEFAULT_MODES,
        metavar="N",
        help=f"number of beam mode shapes to draw (default: {DEFAULT_MODES})",
    )
    parser.add_argument(
        "--dpi",
        type=_dpi,
        default=DEFAULT_DPI,
        help=f"resolution of the PNG files (default: {DEFAULT_DPI}; width is 10 in)",
    )
    parser.set_defaults(func=run)


def output_dir_for(result: Path, output_dir: Path | None) -> Path:
    """The directory the figures go to: ``output_dir`` or ``<stem>_plots`` beside RESULT."""
    if output_dir is not None:
        return output_dir
    return result.with_name(result.stem + "_plots")


def run(args: argparse.Namespace) -> int:
    """Load the result, then make and write each selected figure in turn."""
    import matplotlib

    matplotlib.use("Agg")  # this process never needs a display

    from vbi_ros.io.result_npz import load_result
    from vbi_ros.plots import figures

    result: Path = args.result
    if result.is_dir():  # a campaign folder (vbi-ros campaign): the SHM pipeline's figures
        from vbi_ros.campaign.cli_hooks import plot_folder

        return plot_folder(result, args.output_dir)
    res = load_result(result)  # validate before creating anything

    names: list[str] | None = None
    if args.figures:
        names = [n for group in args.figures for n in group]
    out = output_dir_for(result, args.output_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(
            f"{out}: cannot create the output directory ({exc.strerror or exc})"
        ) from None

    for stem, make in figures.planned_figures(res, names, args.modes):
        path = out / f"{stem}.png"
        fig = make()
        try:
            figures.save_png_atomic(fig, path, args.dpi)
        except OSError as exc:
            raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from None
        finally:
            fig.clear()
        print(path, flush=True)
    return 0
