"""`biped-adrc gait`: design a periodic walking gait (hybrid zero dynamics) and check its
orbit's stability by the Poincare return map of full simulations."""

from __future__ import annotations

import numpy as np

from biped_adrc.core.transport import SIMULATOR
from biped_adrc.hzd.design import DesignSpec, GaitDesign
from biped_adrc.hzd.figures import gait_figures
from biped_adrc.hzd.gait import Gait, VirtualConstraints, resolve_gait
from biped_adrc.hzd.poincare import describe, return_map
from biped_adrc.hzd.stance import PinnedStance
from biped_adrc.model.robot import Robot
from biped_adrc.run import transports
from biped_adrc.run.scenario import Scenario

from .common import Progress, check_outputs, make_parent, set_overrides, write_json


def add_parser(sub) -> None:
    p = sub.add_parser("gait", help="design a walking gait on the joints alone (HZD) and check its stability",
                       description="Hybrid-zero-dynamics walking for the planar biped (docs/walking.md): 'design' "
                                   "finds Bezier virtual constraints of the four joints with a periodic orbit "
                                   "through the impact; 'check' computes the Poincare return map of a walking "
                                   "scenario by full simulations and says whether the orbit is exponentially stable.")
    verbs = p.add_subparsers(dest="verb", metavar="VERB", required=True)
    d = verbs.add_parser("design", help="find a periodic gait at a speed and step length (scipy SLSQP)",
                         description="Find the virtual constraints y = q_a - h_d(theta) of a periodic walking gait: "
                                     "invariant through the impact by construction, minimising the integral of "
                                     "|u|^2 per metre subject to the speed and step length, the swing foot's "
                                     "clearance, the stance foot's friction cone and unilateral force, the torque "
                                     "limit and a stable zero dynamics. A one-line error when no gait meets them.",
                         epilog="JSON: the gait file's [gait.orbit] values, iterations, evaluations, out.")
    spec = DesignSpec()
    d.add_argument("--speed", type=float, default=spec.speed, help=f"average forward speed, m/s (default {spec.speed:g})")
    d.add_argument("--step-length", type=float, default=spec.step_length,
                   help=f"foot-to-foot distance at touchdown, m (default {spec.step_length:g})")
    d.add_argument("--degree", type=int, default=spec.degree, help=f"Bezier degree M, 3..9 (default {spec.degree})")
    d.add_argument("--torque-limit", type=float, default=spec.torque_limit,
                   help=f"largest joint torque along the gait, N m (default {spec.torque_limit:g})")
    d.add_argument("--friction", type=float, default=spec.friction,
                   help=f"friction coefficient the stance foot may use (default {spec.friction:g})")
    d.add_argument("--clearance", type=float, default=spec.clearance,
                   help=f"swing foot height at mid-step at least, m (default {spec.clearance:g})")
    d.add_argument("--iterations", type=int, default=spec.iterations,
                   help=f"SLSQP iterations at most (default {spec.iterations})")
    d.add_argument("--urdf", default="urdf/planar_biped.urdf", help="the robot (default: the built-in planar biped)")
    d.add_argument("--out", metavar="PATH", required=True, help="the gait file to write (TOML)")
    d.add_argument("--plots", metavar="DIR", help="write the gait's figures (constraints, limit cycle, friction) to DIR")
    d.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH ('-' for stdout)")
    d.add_argument("--quiet", action="store_true", help="print nothing but errors")
    d.set_defaults(func=design)
    c = verbs.add_parser("check", help="Poincare return map of a walking scenario: is the orbit exponentially stable?",
                         description="Start the scenario's robot on the mid-stance section of the gait's orbit, walk "
                                     "until it settles, and fit the return map's Jacobian from one-step simulations "
                                     "of perturbed starts (docs/walking.md). Exit 0 when every eigenvalue is inside "
                                     "the unit circle, 6 when not.",
                         epilog="JSON: gait, scenario, stable, eigenvalues ([re, im]), largest_modulus, fixed_point, "
                                "residual, scatter, step_time_s, simulations.")
    c.add_argument("gait", help="gait file, or a shipped gait's name (planar_walk)")
    c.add_argument("--scenario", default="planar-walk-rigid",
                   help="the walking scenario to simulate (default: planar-walk-rigid, the HZD's own rigid floor)")
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set controller.name=hzd-pd (repeatable)")
    c.add_argument("--json", metavar="PATH", help="write the results as JSON to PATH ('-' for stdout)")
    c.add_argument("--quiet", action="store_true", help="print nothing but errors")
    c.set_defaults(func=check)


def design(args) -> int:
    check_outputs({"--json": args.json, "--out": args.out}, {"--plots": args.plots})
    spec = DesignSpec(speed=args.speed, step_length=args.step_length, degree=args.degree,
                      torque_limit=args.torque_limit, friction=args.friction, clearance=args.clearance,
                      iterations=args.iterations)
    robot = Robot.from_urdf(args.urdf)
    model = PinnedStance(robot, VirtualConstraints(Gait(((0.0,) * 3,) * 4, -0.1, 0.1, args.urdf), robot))
    problem = GaitDesign(model, spec)
    bar = Progress("gait design", not args.quiet)
    try:
        gait, solution = problem.solve(progress=lambda i, cost, violation: bar(i / spec.iterations))
    finally:
        bar.close()
    gait = Gait(gait.alpha, gait.theta_plus, gait.theta_minus, args.urdf, gait.orbit)
    make_parent(args.out)
    gait.save(args.out, f"A walking gait of {args.urdf} (biped-adrc gait design --speed {args.speed:g} "
                        f"--step-length {args.step_length:g} --degree {args.degree} --torque-limit {args.torque_limit:g} "
                        f"--friction {args.friction:g} --clearance {args.clearance:g}).\n"
                        "Hybrid-zero-dynamics virtual constraints of the four joints over the phase theta;\n"
                        "[gait.orbit] is the periodic orbit as designed (docs/walking.md).")
    if args.plots:
        gait_figures(gait, solution, robot.names.index("alpha"), problem.weight, spec.friction, args.plots)
    o = gait.orbit
    result = {**o.__dict__, "iterations": problem.iterations, "evaluations": problem.evaluations, "out": args.out}
    if not args.quiet:
        print(f"gait: {o.speed_mps:.3f} m/s, steps of {o.step_length_m:.3f} m in {o.step_time_s:.3f} s; largest torque "
              f"{o.max_torque:.1f} N m, friction needed {o.friction_needed:.3f}, cost of transport "
              f"{o.cost_of_transport:.3f}; zero dynamics' return-map slope {o.zero_dynamics_slope:.3f} "
              f"({problem.iterations} iterations) -> {args.out}")
    write_json(args.json, result)
    return 0


def check(args) -> int:
    check_outputs({"--json": args.json})
    path = resolve_gait(args.gait)
    overrides = set_overrides({"reference.gait": str(path.resolve())}, args.overrides)
    transports.require(Scenario.load(args.scenario, overrides), SIMULATOR, "gait check")
    bar = Progress("gait check", not args.quiet)
    try:
        result = return_map(args.scenario, overrides, progress=lambda what, done: bar(done))
    finally:
        bar.close()
    if not args.quiet:
        print(f"# {args.gait} on scenario '{args.scenario}'")
        print(describe(result))
    write_json(args.json, {"gait": str(args.gait), "scenario": args.scenario, "stable": result.stable,
                           "eigenvalues": [[float(z.real), float(z.imag)] for z in result.eigenvalues],
                           "largest_modulus": float(np.max(np.abs(result.eigenvalues))),
                           "fixed_point": result.fixed_point.tolist(), "residual": result.residual,
                           "scatter": result.scatter, "step_time_s": result.step_time,
                           "simulations": result.simulations})
    return 0 if result.stable else 6
