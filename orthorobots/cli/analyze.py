"""One design or robot at a time: ``urdf``, ``analyze``, ``certify``, ``classify`` and ``compare``."""

from __future__ import annotations

import argparse
import json

from orthorobots._paths import URDF_SUFFIXES, check_output_path
from orthorobots.cli._args import analysis_options, design_from, json_detail, target_from, write_stdout, wrote
from orthorobots.cli._options import (
    PLOT_HELP,
    Command,
    add,
    add_analysis_options,
    add_chain_options,
    add_design_options,
    output_file,
    preset_name,
    robot_name,
)
from orthorobots.robot.design import PRESETS

__all__ = ["COMMANDS"]


# -- urdf ----------------------------------------------------------------------------------------------------------
def _urdf_options(p: argparse.ArgumentParser) -> None:
    add_design_options(p)
    add(p, "-o", metavar="PATH", help="output file (default: standard output)",
        check=output_file(URDF_SUFFIXES, stdout="-"))
    p.add_argument("--name", default="orthogonal_3r", help="robot name in the URDF")
    p.add_argument("--list-presets", action="store_true", help="list the preset designs and exit")


def _urdf(args, parser) -> int:
    if args.list_presets:
        for name, design in PRESETS.items():
            lengths = ", ".join(f"{k}={v:g}" for k, v in design.as_dict().items() if v)
            print(f"{name:10s} {lengths:30s} {design.describe_type()}")
        return 0
    design = design_from(args, parser)
    from orthorobots.robot.urdf import urdf_string

    text = urdf_string(design, name=args.name)
    if args.output in (None, "-"):
        write_stdout(text, "write the URDF to a file with -o PATH")
    else:
        out = check_output_path(args.output, "-o", suffixes=URDF_SUFFIXES, create_parents=True)
        def write():
            out.write_text(text, encoding="utf-8")
            return out

        wrote(out, write, f" ({design.describe_type()})")
    return 0


# -- analyze and certify -------------------------------------------------------------------------------------------
def _analyze_options(p: argparse.ArgumentParser) -> None:
    add_design_options(p)
    add_analysis_options(p)
    add(p, "--json")
    add(p, "--detail")
    add(p, "--plot", help="draw the half-section (paper Figs. 4-6); " + PLOT_HELP)
    p.add_argument("--field", choices=("regions", "kinv"), default="regions",
                   help="what --plot shades under the curves: the regions by number of IK solutions (default) or a "
                        "k^-1 heat map with a colour bar")
    p.add_argument("--certify", action="store_true",
                   help="prove both squares by interval arithmetic (see 'orthorobots certify')")
    export = p.add_argument("--export", default=None, metavar="FILE",
                            help="write the section's geometry (.json: boundary, singular and kmin curves, regions, "
                                 "both squares and what limits each, the k^-1 grid; .csv: the curves)")
    export.check = output_file((".json", ".csv"))
    add_chain_options(p)
    add(p, "--no-progress")


def _analyze(args, parser) -> int:
    from orthorobots.analysis.pipeline import analyze
    from orthorobots.analysis.report import format_analysis

    detail = json_detail(args, parser)
    result = analyze(target_from(args, parser), options=analysis_options(args, both_postures=True))
    payload = result.to_dict()
    certificate = None
    if args.certify:
        from orthorobots.proof.certificate import certify

        certificate = certify(result, progress=not args.no_progress)
        payload["certificate"] = certificate.to_dict(detail)
    if args.json:
        print(json.dumps(payload, indent=2))
    else:
        print(format_analysis(result))
        if certificate is not None:
            print(f"certificate (interval arithmetic): {certificate.status.upper()}")
            print(certificate.summary())
    if args.plot:
        from orthorobots.figures.common import save_figure
        from orthorobots.figures.section import plot_section  # not .plotting: the maps' scipy is not needed here

        wrote(args.plot, lambda: save_figure(plot_section(result, field=args.field), args.plot))
    if args.export:
        from orthorobots.analysis.geometry import section_geometry

        wrote(args.export, lambda: section_geometry(result).export(args.export))
    return 0 if certificate is None or certificate.status in ("proved", "empty") else 1


def _certify_options(p: argparse.ArgumentParser) -> None:
    add_design_options(p)
    add_analysis_options(p)
    add_chain_options(p)
    add(p, "--json")
    add(p, "--detail")
    p.add_argument("--quick", action="store_true", help="the sampled check instead (fast, not a proof)")
    add(p, "--max-boxes")
    add(p, "--no-progress")


def _certify(args, parser) -> int:
    from orthorobots.analysis.pipeline import analyze
    from orthorobots.analysis.report import format_analysis

    detail = json_detail(args, parser)
    result = analyze(target_from(args, parser), options=analysis_options(args))
    if args.quick:
        from orthorobots.proof.certificate import quick_check

        check = quick_check(result)
        payload, ok = check.to_dict(), check.passed
        text = f"sampled check (not a proof): {'PASSED' if ok else 'FAILED'}\n{check.summary()}"
    else:
        from orthorobots.proof.certificate import certify

        cert = certify(result, max_boxes=args.max_boxes, progress=not args.no_progress)
        payload, ok = cert.to_dict(detail), cert.status in ("proved", "empty")
        text = f"certificate (interval arithmetic): {cert.status.upper()} in {cert.seconds:.2f} s\n{cert.summary()}"
    if args.json:
        print(json.dumps({"analysis": result.to_dict(), "certificate": payload}, indent=2))
    else:
        print(format_analysis(result))
        print(text)
    return 0 if ok else 1


# -- classify and compare ------------------------------------------------------------------------------------------
def _classify_options(p: argparse.ArgumentParser) -> None:
    add_design_options(p)
    add(p, "--resolution", default=128, help="grid steps across the reach for regions and voids (default 128)")
    add(p, "--json")


def _classify(args, parser) -> int:
    from orthorobots.analysis.topology import classify, format_topology

    result = classify(design_from(args, parser), resolution=args.resolution)
    print(json.dumps(result.to_dict(), indent=2) if args.json else format_topology(result))
    return 0


def _compare_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", dest="items", action="append", type=preset_name, metavar="NAME",
                   help="a preset design (repeatable; order kept)")
    p.add_argument("--robot", dest="items", action="append", type=robot_name, metavar="NAME",
                   help="an example-robot-data robot with a default chain (repeatable)")
    add(p, "--kmin")
    add(p, "--resolution")
    add(p, "--json")
    add(p, "--plot", help="bar chart of eta and a_regular/rho_max, and the sections; " + PLOT_HELP)


def _compare(args, parser) -> int:
    from orthorobots.search.compare import DEFAULT_ITEMS, compare

    result = compare(args.items or DEFAULT_ITEMS, kmin=args.kmin, resolution=args.resolution)
    print(json.dumps(result.to_dict(), indent=2) if args.json else result.table_markdown())
    if args.plot:
        from orthorobots.figures.common import save_figure
        from orthorobots.figures.compare import plot_comparison

        wrote(args.plot, lambda: save_figure(plot_comparison(result), args.plot))
    return 0


COMMANDS = (
    Command("urdf", "write the URDF of a design",
            "Write the URDF of a 3R orthogonal design (modified DH, Khalil-Kleinfinger), lengths in any unit;\n"
            "the file loads in Pinocchio, yourdfpy and check_urdf.",
            "orthorobots urdf --r2 1 --d4 1.5 -o c.urdf", _urdf_options, _urdf),
    Command("analyze", "half-section, regular workspace, RDW and eta of a design",
            "Compute the workspace half-section, the singular curves, the largest singularity-free square\n"
            "(regular workspace), the largest square with k^-1 > kmin (RDW) and eta = a_RDW / rho_max of one\n"
            "design (lengths in any unit; eta is unitless), or of a robot's positioning chain (--urdf/--robot).",
            "orthorobots analyze --preset fig4-C --certify --plot fig4-C.png", _analyze_options, _analyze),
    Command("certify", "prove (or refute) the squares of an analysis by interval arithmetic",
            "Analyse a design or a robot chain, then prove each square by interval arithmetic over a box\n"
            "covering of the joint torus (orthorobots.proof): the regular square holds no image of a singular\n"
            "configuration and lies in the workspace; every point of the RDW square has an IK solution with\n"
            "k^-1 > kmin (--posture fixed: one IK branch over the whole square). Each square is proved,\n"
            "refuted (with a witness point) or undecided (box budget used). --quick: the sampled check.",
            "orthorobots certify --preset fig12-C --json", _certify_options, _certify),
    Command("classify", "workspace topology of a design: cusps, nodes, IK-solution regions, voids",
            "Classify the workspace of a design: cusps and nodes of the singular curves, regions of 0, 2\n"
            "and 4 IK solutions, voids, the family and type of the paper's tree (lengths in any unit).",
            "orthorobots classify --d2 1 --d3 2 --r2 1 --d4 1.5", _classify_options, _classify),
    Command("compare", "robots' positioning chains beside the paper's Fig. 12 designs",
            "Set designs and real robots' positioning chains side by side, every length divided by the\n"
            "reach rho_max: a_regular / rho_max and eta. Default items: the paper's Fig. 12 designs, the UR5\n"
            "and the Panda.",
            "orthorobots compare --preset fig12-C --preset fig12-H --robot ur5 --plot compare.png",
            _compare_options, _compare),
)
