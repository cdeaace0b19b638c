"""Command line: ``edmps-drake <command>``."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from . import __version__
from ._atomic import write_text

#: Errors of the operating system that a user's path causes (not bugs): the CLI
#: reports them like a ValueError.
_USER_OS_ERRORS = (FileNotFoundError, FileExistsError, IsADirectoryError, NotADirectoryError, PermissionError)


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors are one line naming the option (``prog: error: ...``), exit 2, without the
    usage banner: the option and what it takes are in the message; ``--help`` shows the rest."""

    def error(self, message: str):
        import re

        # "argument --seed: --seed must be ..." (our types name their flag): said once.
        message = re.sub(r"^argument ([^:]+): \1:? ", r"\1 ", _one_line(message))
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# -- numeric options, range-checked as they are parsed ------------------------
#: Largest --seed: numpy's seeds are unsigned 32-bit for the legacy generators the scene uses.
MAX_SEED = 2**32 - 1
#: Longest --duration (s) of a reach: the demonstrated reaches last 1-3 s; four reaches of 60 s already
#: simulate for about 4 minutes and take far longer than that at this simulation's real-time factor.
MAX_REACH_DURATION = 60.0
#: Largest |F| of --push (N): a push that tests the impedance is tens of newtons (the experiments'
#: recorded pick-up uses 30 N); a larger number is a typo or a unit mistake.
MAX_PUSH_FORCE = 1000.0
#: Largest |D| of --move-target (m): the table is 1 m across.
MAX_MOVE_DISTANCE = 1.0
#: Latest T of --push / --move-target (s): an hour of simulated time is beyond any pick-up run.
MAX_EVENT_TIME = 3600.0
#: Largest --phase-stopping gain (1/m²): at 1e6 a 1 mm tracking error already halves the phase speed.
MAX_ERROR_GAIN = 1e6


def _integer(flag: str, minimum: int, maximum: int, why: str = ""):
    """argparse type: an integer within [minimum, maximum]; the error names ``flag``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not minimum <= value <= maximum:
            raise argparse.ArgumentTypeError(
                f"{flag} must be an integer from {minimum} to {maximum}{' (' + why + ')' if why else ''}; got {text!r}"
            )
        return value

    return parse


def _real(flag: str, minimum: float, maximum: float, strict_minimum: bool = False, why: str = ""):
    """argparse type: a finite number within (or [) minimum, maximum]; the error names ``flag``."""

    def parse(text: str) -> float:
        import math

        try:
            value = float(text)
        except ValueError:
            value = math.nan
        low_ok = value > minimum if strict_minimum else value >= minimum
        if not (math.isfinite(value) and low_ok and value <= maximum):
            bound = f"{'>' if strict_minimum else '>='} {minimum:g} and <= {maximum:g}"
            raise argparse.ArgumentTypeError(
                f"{flag} must be a finite number {bound}{' (' + why + ')' if why else ''}; got {text!r}"
            )
        return value

    return parse


# -- output paths, checked before any work starts -----------------------------
def _probe_writable(folder: Path, option: str, given: str) -> None:
    """``ValueError`` unless a file can be created in the existing ``folder`` (tried for real: as root,
    ``os.access`` says yes to read-only file systems)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as error:
        raise ValueError(
            f"{option} {given}: cannot write in the folder {folder} ({error.strerror or error}); "
            "choose a folder you can write to"
        ) from None


def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_output_folder(given: str, files: tuple[str, ...] = (), option: str = "--out") -> Path:
    """Makes sure the folder ``given`` can take ``files``; creates it. ``ValueError`` naming the problem.

    Refused: an existing file at ``given``, a path under a file, a folder
    that cannot be written, and a folder where one of ``files`` would go.
    """
    folder = Path(given)
    if folder.exists() and not folder.is_dir():
        raise ValueError(
            f"{option} {given} is an existing file, but a folder is wanted (for "
            f"{', '.join(files) or 'the outputs'}); choose another path or remove the file"
        )
    existing = _nearest_existing(folder)
    if not existing.is_dir():
        raise ValueError(f"{option} {given} lies under {existing}, which is a file, not a folder; choose another path")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(
            f"{option} {given}: cannot create the folder ({error.strerror or error}); choose a folder you can write to"
        ) from None
    _probe_writable(folder, option, given)
    for name in files:
        if (folder / name).is_dir():
            raise ValueError(
                f"{option} {given}: {folder / name} is a folder, but the file {name} is to be "
                "written there; remove or rename that folder"
            )
        _check_replaceable(folder / name, f"{option} {given}")
    return folder


def _check_replaceable(path: Path, option: str) -> None:
    """``ValueError`` if the existing file ``path`` is read-only. Outputs are swapped in by renaming
    (``_atomic``), which the folder's permission alone would allow, so a file someone protected would
    be replaced silently; and as root ``os.access`` says yes to any mode. Its mode bits decide."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        return
    if not (mode & 0o222) or not os.access(path, os.W_OK):
        raise ValueError(
            f"{option}: the existing file {path} is read-only and would be replaced; make it "
            f"writable (chmod u+w {path}) or choose another output"
        )


def check_output_file(given: str, option: str = "--out") -> Path:
    """Makes sure the file ``given`` can be written (its folder is created). ``ValueError`` naming the problem.

    Refused: a folder at ``given``, a path under a file, a folder that cannot
    be written. An existing file is overwritten, as with any output.
    """
    path = Path(given)
    if path.is_dir() or given.endswith(("/", os.sep)):
        raise ValueError(f"{option} {given} is a folder, but a file is wanted (e.g. {path / 'skill.npz'})")
    check_output_folder(str(path.parent), option=f"{option} {given}: its folder")
    _check_replaceable(path, f"{option} {given}")
    return path


#: Exit code after Ctrl-C: 128 + SIGINT, what a shell reports for a process SIGINT stopped.
INTERRUPTED_EXIT = 130


def _one_line(error: BaseException) -> str:
    """The message of ``error`` on one line (the CLI prints one line per error)."""
    return " ".join(str(error).split())


def _demo(args: argparse.Namespace) -> int:
    from .demo import run_reference_demo
    from .metrics import format_tables

    if args.out:
        check_output_folder(args.out, ("indicators.json",))
    rows = run_reference_demo(axis_system=args.axis_system)
    print(f"EDMP on the built-in reference demonstration (axis system: {args.axis_system})\n")
    print(format_tables(rows))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_text(out / "indicators.json", json.dumps({k: v.as_dict() for k, v in rows.items()}, indent=2))
        print(f"\nwrote {out / 'indicators.json'}")
    return 0


def _read_demos(names: list[str], args: argparse.Namespace, progress, side: str | None = None) -> tuple[list, object]:
    """The demonstrations of ``names`` (files, or the word ``synthetic``) and the hand frame their markers need
    (of ``side``, default ``--side``)."""
    side = args.side if side is None else side
    from .mocap import MarkerTrajectories, hand_cluster, load_vicon_csv, styloids, synthetic_pickup_demonstrations
    from .mocap.files import load_demonstration_file

    if names == ["synthetic"]:
        synthetic = synthetic_pickup_demonstrations(n_demos=args.n_synthetic, seed=args.seed)
        progress(f"generated {len(synthetic.markers)} synthetic demonstrations (seed {args.seed})")
        return synthetic.markers, synthetic.spec
    demos = []
    for i, name in enumerate(names, 1):
        demos.append(load_demonstration_file(name, units=args.units))
        progress(f"[{i}/{len(names)}] read {name}")
    spec = None
    if any(isinstance(d, MarkerTrajectories) for d in demos):
        static = load_vicon_csv(args.static, units=args.units) if args.static else None
        if args.hand_frame == "styloids" and static is None:
            raise ValueError("--hand-frame styloids needs --static STATIC.csv (the static calibration trial)")
        spec = hand_cluster(side) if args.hand_frame == "cluster" else styloids(side, static)
    return demos, spec


def group_side(name: str, default: str) -> str:
    """The hand side of a --library group: its folder name's suffix ``_L`` / ``-L`` (``_R`` / ``-R``), else
    ``default`` (--side)."""
    for side in ("L", "R"):
        if name.upper().endswith((f"_{side}", f"-{side}")):
            return side
    return default


#: Demonstration files a --library group folder may hold.
DEMO_SUFFIXES = (".csv", ".c3d", ".npz")


def library_groups(given: str) -> list[tuple[str, list[str]]]:
    """``--library DIR``'s groups: (subfolder name, its demonstration files), sorted; ``ValueError`` naming the
    folder when it holds no group or a group holds no demonstration."""
    folder = Path(given)
    if not folder.is_dir():
        raise ValueError(
            f"--library {given} is not a folder; give a folder with one subfolder of demonstration files per skill"
        )
    groups = []
    for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
        files = sorted(
            str(f)
            for f in sub.iterdir()
            if f.is_file() and f.suffix.lower() in DEMO_SUFFIXES and not f.name.lower().endswith("_static.csv")
        )
        if not files:
            raise ValueError(
                f"--library {given}: group folder {sub} holds no demonstration file "
                f"({', '.join(DEMO_SUFFIXES)}); put each skill's demonstrations in its own subfolder"
            )
        groups.append((sub.name, files))
    if not groups:
        raise ValueError(f"--library {given} holds no subfolder; give one subfolder of demonstration files per skill")
    return groups


def _learn(args: argparse.Namespace) -> int:
    import numpy as np

    from .learning import SkillLibrary, learn_from_demonstrations
    from .mocap import demonstrations_as_poses

    def progress(message: str) -> None:
        print(f"  {message}", flush=True)

    if args.library is not None and args.demos:
        raise ValueError("give either DEMOS (one skill) or --library DIR (one skill per subfolder), not both")
    if args.library is None and not args.demos:
        raise ValueError("give DEMOS (files or 'synthetic') or --library DIR (one subfolder of files per skill)")
    check_output_file(args.out)
    if args.library == "synthetic":
        from .pickup.library import pickup_library

        library = pickup_library(progress=progress)
        library.save(args.out)
        print(f"wrote {args.out}")
        return 0
    groups = library_groups(args.library) if args.library is not None else [("skill", args.demos)]
    learned = []
    for name, names in groups:
        if args.library is not None:
            print(f"group {name}: {len(names)} demonstration file(s)", flush=True)
        demos, spec = _read_demos(names, args, progress, group_side(name, args.side))
        poses = demonstrations_as_poses(
            demos, spec, segment=not args.no_segment, keep_outlier_segments=args.keep_outliers
        )
        skill = learn_from_demonstrations(
            poses,
            n_components=args.n_components,
            n_basis=args.n_basis,
            progress=progress,
            allow_goal_disagreement=args.allow_goal_disagreement,
        )
        learned.append(skill)
        k = skill.stiffness
        print(
            f"learned from {skill.n_demonstrations} demonstrations: mean duration {skill.mean.duration:.2f} s, "
            f"translational stiffness {k.translational_stiffness.min():.0f}-{k.translational_stiffness.max():.0f} "
            f"N/m, rotational {k.rotational_stiffness.min():.1f}-{k.rotational_stiffness.max():.1f} N·m/rad, "
            f"largest position std "
            f"{1e3 * np.sqrt(np.diagonal(skill.covariance[:, :3, :3], axis1=1, axis2=2).max()):.1f} mm"
        )
    if args.library is None:
        learned[0].save(args.out)
    else:
        library = SkillLibrary(learned, [name for name, _ in groups]).fit()
        cover = library.coverage()
        print(
            f"library of {len(learned)} skills: covers {100 * cover.fraction:.1f} % of {len(cover.axes):,} goal "
            f"axes by the paper's bars ({library.criteria_} PCCr; single skills "
            + ", ".join(f"{n} {100 * f:.1f} %" for n, f in zip(library.names_, cover.per_skill))
            + ")"
        )
        library.save(args.out)
    print(f"wrote {args.out}")
    return 0


def _perturbation(flag: str, what: str, unit: str, largest: float, why: str):
    """argparse type of ``VALUE@T``: (value, time s), both finite, |value| <= ``largest``,
    0 <= T <= :data:`MAX_EVENT_TIME`."""

    def parse(text: str) -> tuple[float, float]:
        import math

        try:
            value, at = (float(part) for part in text.split("@"))
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{flag} takes {what}@T ({unit} at T seconds), e.g. 30@0.8; got {text!r}"
            ) from None
        if not (math.isfinite(value) and math.isfinite(at) and 0.0 <= at <= MAX_EVENT_TIME):
            raise argparse.ArgumentTypeError(
                f"{flag}: {what} and T must be finite numbers, 0 <= T <= {MAX_EVENT_TIME:g} s; got {text!r}"
            )
        if abs(value) > largest:
            raise argparse.ArgumentTypeError(
                f"{flag}: |{what}| must be at most {largest:g} {unit} ({why}); got {text!r}"
            )
        return value, at

    return parse


def _fraction(flag: str):
    """argparse type of a fraction in [0, 1)."""

    def parse(text: str) -> float:
        from .systems.robot.model_error import check_model_error

        try:
            return check_model_error(text, flag)
        except ValueError as error:
            raise argparse.ArgumentTypeError(str(error)) from None

    return parse


def _pickup(args: argparse.Namespace) -> int:
    import numpy as np

    from .metrics import Indicators, format_tables
    from .pickup import PickupOptions, run_pickup_scenario
    from .pickup.run import was_interrupted
    from .pickup.assess import SUCCESS_HEIGHT

    if args.out:
        check_output_folder(args.out, ("report.json", "trajectory.npz", "meshcat.html"))
    library = None
    if args.library is not None:
        from .learning import SkillLibrary

        if args.demos != ["synthetic"]:
            raise ValueError("give either --demos (learn one skill) or --library FILE (its skills), not both")
        library = SkillLibrary.load(args.library)  # a bad file is one line before anything runs
    elif args.side_grasps is not None and args.side_grasps > 0:
        raise ValueError(
            "--side-grasps needs --library FILE: a side grasp is 90° from the demonstrated grasp, "
            "outside what one skill covers"
        )
    demos = "synthetic" if args.demos == ["synthetic"] else args.demos
    options = PickupOptions(
        reach_duration=args.duration,
        stiffness=args.stiffness,
        push=args.push,
        move_target=args.move_target,
        model_error=args.model_error,
        disturbance_observer=not args.no_disturbance_observer,
        **({} if args.phase_stopping is None else {"error_gain": args.phase_stopping}),
    )
    report = run_pickup_scenario(
        demos,
        seed=args.seed,
        out_dir=args.out,
        with_meshcat=not args.no_meshcat,
        options=options,
        progress=lambda m: print(m, flush=True),
        drake_models_path=args.drake_models,
        library=library,
        side_grasps=args.side_grasps,
    )
    if was_interrupted(report):
        done = sum(t.completed for t in report.targets)
        print(
            f"edmps-drake pickup: {report.run['error']}; "
            + (
                f"wrote {args.out}/report.json ({done} of {len(report.targets)} bottles done) and "
                f"{args.out}/trajectory.npz"
                if args.out
                else "nothing written (no --out)"
            ),
            file=sys.stderr,
        )
        return INTERRUPTED_EXIT
    rows = {t.name: Indicators.from_dict(t.indicators) for t in report.targets if t.indicators}
    if rows:
        print(
            "\nIndicators of the executed reaches (the hand as logged) against the learned mean (goals: the live "
            "pre-grasp goals\nat hand-over, starts: the measured hand poses; θ and v relative to the skill's "
            "reference orientation)\n"
        )
        print(format_tables(rows))
    print(
        f"\nExecution on the simulated Panda: one continuous run, {report.run['stiffness']} stiffness, reaches of "
        + ", ".join(f"{tau:.1f}" for tau in report.run.get("reach_durations_s", []))
        + " s (at least --duration, "
        f"longer where the path would pass {report.run.get('speed_limit_m_per_s')} m/s)"
    )
    print(
        f"{'target':10s}{'lifted':>8s}{'height cm':>11s}{'track RMS mm':>14s}{'track RMS deg':>15s}"
        f"{'track max mm':>14s}{'phase delay s':>15s}{'others moved mm':>17s}"
    )
    for t in report.targets:
        print(
            f"{t.name:10s}{'yes' if t.success else 'NO':>8s}{100 * t.lift_height_m:11.1f}"
            f"{1e3 * t.tracking_rms_position_m:14.2f}{np.degrees(t.tracking_rms_orientation_rad):15.2f}"
            f"{1e3 * t.tracking_max_position_m:14.2f}{t.phase_delay_s:15.3f}"
            f"{1e3 * t.max_neighbour_displacement_m:17.3f}"
        )
    for t in report.targets:
        if t.skill_choice:
            print(
                f"{t.name}: {'side' if t.skill_choice['grasp_tilt_rad'] else 'top'} grasp, reached with "
                f"{t.skill_choice['reason']}"
            )
    for name, p in report.perturbations.items():
        print(
            f"{name}: {p.get('target')} — largest deviation from the commanded path "
            f"{1e3 * p.get('max_deviation_m', float('nan')):.1f} mm, recovered (within "
            f"{1e3 * p.get('recovered_within_m', 3e-3):.0f} mm) {p.get('recovery_time_s', float('nan')):.2f} s "
            "after it ended"
        )
    print(
        f"\n{sum(t.success for t in report.targets)} of {len(report.targets)} bottles lifted; "
        f"{report.sim_time_s:.1f} s simulated in {report.wall_time_s:.1f} s (real-time factor "
        f"{report.realtime_factor:.2f}); largest hand step between 100 Hz samples "
        f"{1e3 * report.run['max_hand_step_m']:.1f} mm ("
        + ("continuous" if report.run.get("continuous") else "NOT continuous")
        + ")"
    )
    model_error = report.run.get("model_error")
    if model_error:
        factors = [f for link in model_error["links"].values() for f in link.values()]
        print(
            f"model error {model_error['fraction']:g} (seed {model_error['seed']}): the controller's link masses "
            f"and inertias scaled by {min(factors):.3f}-{max(factors):.3f}, payload unknown to it, joint "
            "friction in the simulated arm only (factors and friction in report.json); "
            f"{sum(t.lifted for t in report.targets)} of {len(report.targets)} bottles in hand at least "
            f"{100 * SUCCESS_HEIGHT:.0f} cm up, whatever the tracking (success also needs the tracking bars)"
        )
    if report.run.get("error"):
        print(f"the run stopped early: {report.run['error']}")
    if args.out:
        print(
            f"wrote {args.out}/report.json, {args.out}/trajectory.npz"
            + ("" if args.no_meshcat else f" and {args.out}/meshcat.html")
        )
    return 0 if report.all_succeeded else 1


def _experiments(args: argparse.Namespace) -> int:
    from .experiments.run import INDEX, SUMMARY, failed_stages, parse_stages, run_experiments

    stages = parse_stages(args.stages)  # a bad --stages, --out and --scheduler are refused before any work
    out = check_output_folder(args.out, (INDEX, SUMMARY))
    if args.scheduler is not None:
        from .experiments.scheduler_check import check_scheduler

        check_scheduler(args.scheduler)
    try:
        sections = run_experiments(
            out,
            quick=args.quick,
            scheduler=args.scheduler,
            stages=stages,
            progress=lambda message: print(message, flush=True),
        )
    except KeyboardInterrupt:
        print(f"edmps-drake experiments: interrupted; the stages done so far are in {out / INDEX}", file=sys.stderr)
        return 130
    failed = failed_stages(sections)
    for section in failed:
        print(f"edmps-drake experiments: stage {section.key} failed: {section.error}", file=sys.stderr)
    return 1 if failed else 0


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="edmps-drake",
        description="Extended DMPs: learn end-effector poses from demonstrations, generalize them, "
        "and execute them on a simulated Franka Panda.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = commands.add_parser(
        "demo",
        help="learn the built-in reference demonstration, generalize it "
        "to changed goals and print the indicator tables",
    )
    demo.add_argument("--axis-system", choices=("polar", "paper"), default="polar")
    demo.add_argument("--out", help="folder for indicators.json")
    demo.set_defaults(run=_demo)

    learn = commands.add_parser(
        "learn", help="merge demonstrations with GMM-GMR, learn the EDMP and the stiffness schedule, save the skill"
    )
    learn.add_argument(
        "demos", nargs="*", metavar="DEMOS", help="Vicon .csv, .c3d or pose .csv/.npz files, or the word 'synthetic'"
    )
    learn.add_argument(
        "--library",
        metavar="DIR",
        default=None,
        help="learn one skill per subfolder of DIR (its demonstration files; a name ending in _L "
        "or _R sets that group's --side) and write them as one skill library "
        "(edmps_drake.learning.SkillLibrary) to --out; 'synthetic': the pick-up's library "
        "(the built-in reach and three synthetic reaches toward the other goal hemispheres)",
    )
    learn.add_argument("--out", required=True, help="skill (or, with --library, skill library) file to write (.npz)")
    learn.add_argument(
        "--n-components",
        type=_integer("--n-components", 1, 100),
        default=None,
        help="Gaussians of the GMM (default: chosen by BIC)",
    )
    learn.add_argument(
        "--n-basis", type=_integer("--n-basis", 2, 1000), default=25, help="radial basis functions of the EDMP (2-1000)"
    )
    learn.add_argument(
        "--hand-frame",
        choices=("cluster", "styloids"),
        default="cluster",
        help="hand frame preset for marker files (default: the HAN1-4 cluster)",
    )
    learn.add_argument("--side", choices=("R", "L"), default="R")
    learn.add_argument("--static", help="static calibration trial (for --hand-frame styloids)")
    learn.add_argument("--no-segment", action="store_true", help="keep the whole recording, not only the reach")
    learn.add_argument(
        "--keep-outliers",
        action="store_true",
        help="keep a reach whose duration or travel is an outlier among the trials (with a warning)",
    )
    learn.add_argument(
        "--allow-goal-disagreement",
        action="store_true",
        help="merge demonstrations that end apart (another task?) with a warning instead of refusing",
    )
    learn.add_argument(
        "--units",
        choices=("m", "cm", "mm"),
        default=None,
        help="length unit of the positions in the files (default: the file's own: a marker "
        "file's units line or POINT:UNITS, m for pose files)",
    )
    learn.add_argument(
        "--n-synthetic",
        type=_integer("--n-synthetic", 1, 100),
        default=5,
        help="demonstrations for 'synthetic' (1-100)",
    )
    learn.add_argument("--seed", type=_integer("--seed", 0, MAX_SEED), default=0)
    learn.set_defaults(run=_learn)

    pickup = commands.add_parser(
        "pickup", help="learn a reach, generalize it to four bottles and pick them up with the simulated Panda"
    )
    pickup.add_argument(
        "--demos",
        nargs="+",
        default=["synthetic"],
        metavar="synthetic|FILES",
        help="the built-in demonstrations (default) or demonstration files",
    )
    pickup.add_argument(
        "--library",
        metavar="FILE",
        default=None,
        help="a skill library (edmps-drake learn --library; edmps_drake.learning.SkillLibrary): "
        "each reach driven by the skill it chooses for that bottle's grasp, instead of "
        "learning one skill from --demos",
    )
    pickup.add_argument(
        "--side-grasps",
        type=_integer("--side-grasps", 0, 3),
        default=None,
        metavar="N",
        help="with --library: grasp the last N yellow bottles from the side (default 1)",
    )
    pickup.add_argument(
        "--seed", type=_integer("--seed", 0, MAX_SEED), default=0, help="seeds the demonstrations and bottle placement"
    )
    pickup.add_argument("--out", default="out", help="folder for report.json and meshcat.html")
    pickup.add_argument(
        "--duration",
        default=2.0,
        type=_real(
            "--duration",
            0.0,
            MAX_REACH_DURATION,
            strict_minimum=True,
            why="the reach's duration in s; the demonstrated reaches last 1-3 s, and "
            "four reaches of a minute would simulate for hours",
        ),
        help="duration of each reach, s (at least: a reach that would pass 0.45 m/s gets longer)",
    )
    pickup.add_argument(
        "--stiffness",
        choices=("variable", "constant"),
        default="variable",
        help="variable: the learned schedule over the phase (default); constant: its mean, fixed",
    )
    pickup.add_argument(
        "--push",
        metavar="F@T",
        type=_perturbation(
            "--push",
            "F",
            "newtons",
            MAX_PUSH_FORCE,
            "a push that tests the impedance is tens of newtons; the experiments use 30 N",
        ),
        help="push the hand with F newtons along world +y for 0.2 s from T s into the run",
    )
    pickup.add_argument(
        "--move-target",
        metavar="D@T",
        type=_perturbation("--move-target", "D", "metres", MAX_MOVE_DISTANCE, "the table is 1 m across"),
        help="at T s (during a reach) relocate the current target bottle by D m in the table "
        "plane, directly away from its nearest neighbour",
    )
    pickup.add_argument(
        "--phase-stopping",
        default=None,
        metavar="ALPHA_E",
        type=_real(
            "--phase-stopping",
            0.0,
            MAX_ERROR_GAIN,
            why="at 1e6 1/m² a 1 mm tracking error already halves the phase speed",
        ),
        help="phase-stopping gain α_e in 1/m² (default 2500; 0: open-loop phase)",
    )
    pickup.add_argument(
        "--model-error",
        type=_fraction("--model-error"),
        default=0.0,
        metavar="F",
        help="the controller's model of the arm is off: each link's mass and rotational inertia "
        "scaled by a random factor in [1-F, 1+F] (seeded by --seed), and the simulated arm "
        "gets joint friction the model lacks; F in [0, 1), default 0 (exact model)",
    )
    pickup.add_argument(
        "--no-disturbance-observer",
        action="store_true",
        help="do not compensate what the controller's model lacks with the disturbance observer "
        "(gated against pushes; on by default)",
    )
    pickup.add_argument("--no-meshcat", action="store_true", help="do not record a Meshcat animation")
    pickup.add_argument(
        "--drake-models",
        metavar="DIR",
        default=None,
        help="use Drake's own Panda from a local drake_models checkout (the folder holding "
        "franka_description/); default: the bundled example-robot-data Panda",
    )
    pickup.set_defaults(run=_pickup)

    experiments = commands.add_parser(
        "experiments",
        help="reproduce the paper's tables and figures with the "
        "baselines, the region map, the sensitivity study, "
        "Monte-Carlo pick-ups and a recorded pick-up; "
        "writes DIR/index.html",
    )
    experiments.add_argument(
        "--out", required=True, metavar="DIR", help="folder for index.html, summary.json, the figures, tables and data"
    )
    experiments.add_argument(
        "--quick", action="store_true", help="the reduced run (fewer goals, grid points and scenes; same code paths)"
    )
    experiments.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="address of a running Dask scheduler (tcp://host:8786); default: a local cluster, one worker per core",
    )
    experiments.add_argument(
        "--stages",
        metavar="a,b",
        default=None,
        help="run only these stages (comma-separated, run in their fixed order): "
        "tables,figures,region,library,sensitivity,montecarlo,pickup",
    )
    experiments.set_defaults(run=_experiments)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return args.run(args)
    except KeyboardInterrupt:
        # Ctrl-C before a command had anything to keep (the commands that do keep what they did
        # handle it themselves): one line, the shell's code for SIGINT, earlier outputs untouched
        # (every output is written atomically).
        print(
            f"edmps-drake {args.command}: interrupted (Ctrl-C) before anything was written; earlier "
            "outputs are unchanged",
            file=sys.stderr,
        )
        return INTERRUPTED_EXIT
    except (ValueError, *_USER_OS_ERRORS) as error:
        # User errors (a bad file, parameter or path) as one line; anything else is a bug and keeps its traceback.
        print(f"edmps-drake {args.command}: error: {_one_line(error)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
