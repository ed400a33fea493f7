"""``taem law train``: train a feedback law of angle of attack by SQP and save it as JSON.

The training set is flights 0 .. N-1 of the dispersion file drawn with --seed
(``taem_guidance.campaign.spec``): their initial states (the hand-over scatter) are flown by the
onboard predictor, which knows no winds or aerodynamic errors, so the law is trained for the
initial-state scatter and meets the other dispersions only as feedback. The law's file records
the form, the features and their normalization, the parameters, the training set, the seed and
the achieved figures (``taem_guidance.laws.trained_law``).
"""

import argparse
import sys
from pathlib import Path

from taem_guidance.cli import UsageError
from taem_guidance.laws.law_training import DEFAULT_MAX_ITERATIONS, InterfaceTarget, train_law
from taem_guidance.laws.trained_law import MAX_DEGREE, MAX_NEURONS, LawForm, save_law

DEFAULT_DEGREE = 2
DEFAULT_NEURONS = 4


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("law", help="trained feedback laws of angle of attack (train)",
                                   description=__doc__)
    commands = parser.add_subparsers(dest="law_command", required=True, metavar="LAW_COMMAND")
    train = commands.add_parser("train", help="train a polynomial or neural law by SLSQP over a dispersion file's "
                                              "initial states", description=__doc__)
    train.add_argument("--form", choices=[form.label for form in LawForm], required=True, help="law family")
    size = train.add_mutually_exclusive_group()
    size.add_argument("--degree", type=int, help=f"polynomial degree, 0-{MAX_DEGREE} (default {DEFAULT_DEGREE})")
    size.add_argument("--neurons", type=int,
                      help=f"hidden tanh neurons, 1-{MAX_NEURONS} (default {DEFAULT_NEURONS})")
    train.add_argument("--dispersions", type=Path, required=True, metavar="FILE",
                       help="dispersion YAML file (e.g. config/dispersions.yaml)")
    train.add_argument("--cases", type=int, required=True, metavar="N", help="training flights 0 .. N-1 of the file")
    train.add_argument("--seed", type=int, default=0, help="seed of the draws and of a network's initial weights")
    train.add_argument("--max-iterations", type=int, default=DEFAULT_MAX_ITERATIONS, help="SLSQP iteration limit")
    train.add_argument("--interface-gamma-deg", type=float, default=None,
                       help="final flight-path angle every training flight must reach, deg (default: free)")
    train.add_argument("--interface-gamma-tolerance-deg", type=float, default=1.0,
                       help="tolerance of --interface-gamma-deg, deg")
    train.add_argument("--out", type=Path, required=True, metavar="LAW", help="JSON file to write")
    train.set_defaults(func=run_train)


# Per form: its size flag, the other form's flag, the allowed sizes and the default.
_SIZES = {LawForm.POLYNOMIAL: ("degree", "neurons", 0, MAX_DEGREE, DEFAULT_DEGREE),
          LawForm.NEURAL: ("neurons", "degree", 1, MAX_NEURONS, DEFAULT_NEURONS)}


def _size(args: argparse.Namespace, form: LawForm) -> int:
    flag, other, low, high, default = _SIZES[form]
    if getattr(args, other) is not None:
        raise UsageError(f"--{other} does not apply to --form {form.label}, which takes --{flag}")
    size = default if getattr(args, flag) is None else getattr(args, flag)
    if not low <= size <= high:
        raise UsageError(f"--{flag} must be a whole number in [{low}, {high}], got {size}")
    return size


def run_train(args: argparse.Namespace) -> int:
    from taem_guidance.campaign.spec import DispersionSpec

    form = next(f for f in LawForm if f.label == args.form)
    size = _size(args, form)
    if args.cases < 1:
        raise UsageError(f"--cases must be a whole number >= 1, got {args.cases}")
    if args.seed < 0:
        raise UsageError(f"--seed must be a whole number >= 0, got {args.seed}")
    if args.max_iterations < 1:
        raise UsageError(f"--max-iterations must be a whole number >= 1, got {args.max_iterations}")
    if args.out.is_dir() or not args.out.parent.is_dir():
        raise UsageError(f"--out {args.out}: must be a file in an existing folder")
    try:
        target = None if args.interface_gamma_deg is None else InterfaceTarget(args.interface_gamma_deg,
                                                                               args.interface_gamma_tolerance_deg)
        spec = DispersionSpec.load(args.dispersions)
        cases = [spec.draw(args.seed, i).case for i in range(args.cases)]
    except ValueError as error:
        raise UsageError(str(error)) from None
    print(f"training a {form.label} law of {'degree' if form is LawForm.POLYNOMIAL else 'width'} {size} on "
          f"{len(cases)} flights of {args.dispersions} (seed {args.seed})", file=sys.stderr, flush=True)
    size_flag = f"--{_SIZES[form][0]}"
    target_flags = "" if target is None else (f" --interface-gamma-deg {target.flight_path_angle_deg:g} "
                                              f"--interface-gamma-tolerance-deg {target.tolerance_deg:g}")
    record = {"command": f"taem law train --form {form.label} {size_flag} {size} --dispersions {args.dispersions} "
                         f"--cases {args.cases} --seed {args.seed} --max-iterations {args.max_iterations}"
                         f"{target_flags} --out {args.out}",
              "dispersions": str(args.dispersions), "draws": f"flights 0..{args.cases - 1} of seed {args.seed}"}
    try:
        result = train_law(form, size, cases, args.seed, args.max_iterations, target, record)
    except ValueError as error:
        raise UsageError(str(error)) from None
    save_law(result.law, args.out)
    print(f"mean range gain over max L/D {result.initial_mean_gain_percent:+.3f} % -> "
          f"{result.mean_gain_percent:+.3f} % (worst case {result.gains_percent.min():+.3f} %), "
          f"{result.iterations} SLSQP iterations in {result.train_time_s:.1f} s: {result.message}")
    print(f"law written to {args.out}")
    return 0
