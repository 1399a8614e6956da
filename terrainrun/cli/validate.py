"""``terrainrun validate``: reproduce the paper's own experiments on the project's physics.

Subcommands plate, workloop, foot-rotation, tendon, hydrostatic (each with its physical
parameters as options, defaults = the paper's) and all. Each check is one row of a table: the
check, the paper's value with its source ("-" where the paper gives none, e.g. a
model-consistency check), the accepted band, the simulated value, the unit and pass/FAIL
(``validation.report``). ``--json`` prints one JSON object
(SI units); ``--out DIR`` also writes the raw series (CSV) and a plot (PNG) per experiment,
and for ``all`` DIR/validation.md and DIR/validation.json.
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

from terrainrun.model.builder import FOOT_JOINT_DAMPING_NMS, GROUND_FRICTION
from terrainrun.outputs import check_output_dir
from terrainrun.validation import EXPERIMENTS, public, report, run_all, write_outputs
from terrainrun.validation import options as O
from terrainrun.validation.output import public_lines
from terrainrun.validation.stance_foot import STANCE_S


@dataclass(frozen=True)
class Opt:
    """A physical option: CLI flag, default (in the flag's unit), run() keyword, factor to SI."""
    flag: str
    default: object
    kwarg: str
    to_si: float = 1.0
    check: str = "positive"       # positive | nonnegative | fraction | count | stiffness
    help: str = ""
    many: bool = False            # one or more values
    choices: tuple = ()           # check "choice": allowed strings

    @property
    def dest(self) -> str:
        return self.flag.lstrip("-").replace("-", "_")


_ALPHA = Opt("--alpha", 3.5e5, "alpha_N_per_m3", help="granular vertical stress per depth, N/m^3")

OPTIONS: dict[str, tuple[str, list[Opt]]] = {
    "plate": ("plate", [
        Opt("--length-cm", [7.6, 3.8], "lengths_m", 1e-2, many=True,
            help="plate length(s), cm (default both plates A1, A2: 7.6 3.8)"),
        Opt("--width-cm", 2.5, "width_m", 1e-2, help="plate width, cm"),
        Opt("--thickness-cm", 0.6, "thickness_m", 1e-2, help="plate thickness, cm"),
        Opt("--speed", 0.01, "speed_m_per_s", help="penetration and extraction speed, m/s"),
        Opt("--depth-cm", 7.6, "depth_m", 1e-2, help="maximal depth of the bottom face, cm"),
        _ALPHA,
        Opt("--dt", 1e-3, "dt_s", help="time step of the law's update, s"),
        Opt("--granular-model", "paper", "granular_model", check="choice", choices=("paper", "rft"),
            help="vertical law: the paper's Eqn 1 or resistive force theory"),
    ]),
    "tilted-plate": ("tilted_plate", [
        Opt("--beta-deg", [-60.0, -30.0, 0.0, 30.0, 60.0], "betas_deg", check="any", many=True,
            help="plate attack angles, deg"),
        Opt("--gamma-deg", [90.0, 60.0, 30.0, 0.0], "gammas_deg", check="any", many=True,
            help="directions of motion below the horizontal, deg (90 = straight down)"),
        _ALPHA,
        Opt("--depth-cm", 2.0, "depth_m", 1e-2, help="depth at the end of the path, cm"),
    ]),
    "workloop": ("workloop", [
        Opt("--press-depth-mm", [1.5, 3.0, 4.5], "press_depths_m", 1e-3, many=True,
            help="how far the clamped limb moves below first contact, mm (one trial per depth x speed)"),
        Opt("--press-speed", [0.005, 0.01, 0.02, 0.04, 0.08], "press_speeds_m_per_s", many=True,
            help="limb speed down and up, m/s (sets the loading rate)"),
        Opt("--friction", GROUND_FRICTION[0], "friction", help="plate-foot friction coefficient (sandpaper)"),
        Opt("--clearance-mm", 0.02, "clearance_m", 1e-3, "nonnegative", help="initial toe clearance, mm"),
        Opt("--foot-joint-damping", FOOT_JOINT_DAMPING_NMS, "foot_joint_damping_Nms_per_rad", 1.0,
            "nonnegative", help="passive damping of ankle, MP, PP, Nms/rad (default: the model's)"),
        Opt("--timestep", 5e-4, "timestep_s", help="simulation step, s"),
        Opt("--muscle-stiffness", None, "muscle_stiffness_N_per_m", check="stiffness",
            help="relaxed lower-leg muscle in series with the tendon, N/m (default: derived from the"
                 " paper's anesthetized ankle stiffness 1e-3 Nm/rad, k_m = 749 N/m; inf: isometric"
                 " strut, as in the environments)"),
    ]),
    "foot-rotation": ("foot_rotation", [
        Opt("--foot-area-cm2", 1.0, "foot_area_m2", 1e-4, help="hind foot area A_foot, cm^2"),
        Opt("--mass-g", 11.0, "mass_kg", 1e-3, help="body mass, g"),
        Opt("--duty-factor", 0.45, "duty_factor", check="fraction", help="stance fraction D"),
        Opt("--stride-period-s", 0.1, "stride_period_s",
            help="stride period T, s (0.1: omega = 10 pi/(9T) = 35 rad/s as the paper reports)"),
        _ALPHA,
        Opt("--speed", 1.1, "forward_speed_m_per_s", check="nonnegative",
            help="forward speed for E_touchdown, m/s (Table 2 granular)"),
        Opt("--com-height-cm", 2.2, "com_height_m", 1e-2, "nonnegative",
            help="CoM height for E_touchdown, cm (Table 2 granular)"),
        Opt("--steps", 2000, "n_steps", check="count", help="time steps per stance"),
        Opt("--granular-model", "paper", "granular_model", check="choice", choices=("paper", "rft"),
            help="vertical law: the paper's Eqn 1 or resistive force theory"),
    ]),
    "tendon": ("tendon", [
        Opt("--ground-force", 0.3, "ground_force_N", help="mid-stance ground reaction force F_max, N"),
        Opt("--ankle-to-tip-cm", 1.4, "ankle_to_tip_m", 1e-2,
            help="mid-stance horizontal ankle to digit tip distance, cm"),
        Opt("--poses", 50, "n_poses", check="count", help="random joint poses for the geometry check"),
    ]),
    "stance-foot": ("stance_foot", [
        Opt("--ground-force", 0.3, "f_max_N", help="peak mid-stance ground reaction force F_max, N"
            " (applied in the coronal plane, tip to hip)"),
        Opt("--stance-ms", STANCE_S * 1e3, "stance_s", 1e-3, help="stance duration of the half-sine load, ms"
            " (default: Table 2 solid duty factor / stride frequency)"),
        Opt("--timestep", 5e-4, "timestep_s", help="simulation step, s"),
    ]),
    "hydrostatic": ("hydrostatic", [
        Opt("--length-cm", 7.6, "length_m", 1e-2, help="plate length, cm"),
        Opt("--width-cm", 2.5, "width_m", 1e-2, help="plate width, cm"),
        Opt("--thickness-cm", 0.6, "thickness_m", 1e-2, help="plate thickness, cm"),
        Opt("--depth-cm", 1.0, "depth_m", 1e-2, help="depth of the comparison, cm"),
        _ALPHA,
        Opt("--rho-g", 1.0e4, "rho_g_N_per_m3", help="water density times g, N/m^3"),
        Opt("--speed", 0.01, "speed_m_per_s", help="penetration speed, m/s"),
        Opt("--dt", 1e-3, "dt_s", help="time step of the law's update, s"),
        Opt("--granular-model", "paper", "granular_model", check="choice", choices=("paper", "rft"),
            help="vertical law: the paper's Eqn 1 or resistive force theory"),
    ]),
}


def _checked(opt: Opt, value):
    """Validate one option value (named by its flag) and convert it to SI."""
    if opt.check == "count":
        return O.count(opt.flag, value, 1)
    if opt.check == "choice":
        return value
    if opt.check == "any":
        return float(value) * opt.to_si
    if opt.check == "stiffness":      # None: the default (derived); inf: a rigid element
        if value is None or (isinstance(value, float) and value == float("inf")):
            return value
        return O.positive(opt.flag, value) * opt.to_si
    if opt.check == "fraction":
        return O.open_interval(opt.flag, value, 0.0, 1.0) * opt.to_si
    fn = O.positive if opt.check == "positive" else O.nonnegative
    return fn(opt.flag, value) * opt.to_si


def kwargs_from_args(sub: str, args) -> dict:
    out = {}
    for opt in OPTIONS[sub][1]:
        v = getattr(args, opt.dest)
        if opt.many:
            if not v:
                raise ValueError(f"{opt.flag} has no value; allowed: one or more positive numbers")
            out[opt.kwarg] = tuple(_checked(opt, x) for x in v)
        else:
            out[opt.kwarg] = _checked(opt, v)
    return out


def add_parser(sub) -> None:
    p = sub.add_parser("validate", help="reproduce the paper's experiments on the project's physics",
                       description=__doc__)
    vsub = p.add_subparsers(dest="experiment", required=True)
    for name, (_, opts) in OPTIONS.items():
        doc = sys.modules[EXPERIMENTS[OPTIONS[name][0]][0].__module__].__doc__ or ""
        q = vsub.add_parser(name, help=doc.split("(")[0].strip().rstrip(":").lower() or name,
                            description=doc)
        for opt in opts:
            typ = int if opt.check == "count" else str if opt.check == "choice" else float
            extra = {"nargs": "+"} if opt.many else {}
            if opt.choices:
                extra["choices"] = opt.choices
            q.add_argument(opt.flag, type=typ, default=opt.default, dest=opt.dest,
                           help=opt.help + (f" (default {opt.default})" if opt.default is not None else ""),
                           **extra)
        _common(q)
        q.set_defaults(func=run_one, sub=name)
    q = vsub.add_parser("all", help="every experiment with the paper's defaults, one row per check (the paper's "
                                    "value, the accepted band, the simulated value)")
    _common(q)
    q.add_argument("--strict", action="store_true", help="exit with status 1 if any check fails")
    q.set_defaults(func=run_all_cmd)


def _common(q) -> None:
    q.add_argument("--json", action="store_true", help="print one JSON object (SI units) instead of a table")
    q.add_argument("--out", type=Path, default=None, help="directory for CSV (raw series) and PNG (plot)")


def run_one(args) -> int:
    name = OPTIONS[args.sub][0]
    run = EXPERIMENTS[name][0]
    kwargs = kwargs_from_args(args.sub, args)
    if args.out is not None:          # before the experiment runs: nothing computed is lost
        check_output_dir(args.out, "--out")
    result = run(**kwargs)
    if args.out is not None:
        write_outputs(name, result, args.out)
    rows = report.build_rows({name: result})
    doc = public(result)
    if args.json:
        print(json.dumps({**doc, "checks": public({"rows": rows})["rows"]}, indent=2))
        return 0
    lines = public_lines(doc)
    if lines:
        print("\n".join(lines))
    if rows:
        print()
        print(report.text_table(rows))
    return 0


def run_all_cmd(args) -> int:
    if args.out is not None:
        check_output_dir(args.out, "--out")
    command = "terrainrun validate all" + (f" --out {args.out}" if args.out is not None else "")
    doc = run_all(args.out, command=command)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(report.text_table(doc["rows"]))
        if args.out is not None:
            print(f"wrote {Path(args.out) / 'validation.md'} and validation.json", file=sys.stderr)
    return 1 if args.strict and not doc["all_passed"] else 0
