"""``python -m repose_client``: plan, list objects and servers from a shell.

    python -m repose_client --connect tcp/127.0.0.1:7447 plan --scenario stick-one-transition --json
    python -m repose_client plan --object stick --start 0.3,0,0.016,1,0,0,0 --goal 0.35,0.1,0.016,1,0,0,0
    python -m repose_client objects
    python -m repose_client servers

Exit status: 0 with a plan, 1 on a typed planning error (printed as
``KIND: detail``, or as ``{"Err": ...}`` with ``--json``), 2 when no server answers.
"""

from __future__ import annotations

import argparse
import json
import sys

from . import Client, NoReply, PlanError, parse_pose


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m repose_client", description=__doc__.split("\n")[0])
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447", help="a server's or router's Zenoh endpoint")
    ap.add_argument("--config", help="a Zenoh JSON5 configuration file instead (TLS: deploy/client.json5)")
    ap.add_argument("--cell", default="ur3-2f85")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds to wait beyond a request's deadline")
    sub = ap.add_subparsers(dest="command", required=True)
    plan = sub.add_parser("plan", help="plan a scenario, or an object from a start to a goal pose")
    plan.add_argument("--scenario")
    plan.add_argument("--object", default="stick")
    plan.add_argument("--start", type=parse_pose, help="X,Y,Z,QW,QX,QY,QZ (world, object frame)")
    plan.add_argument("--goal", type=parse_pose, help="X,Y,Z,QW,QX,QY,QZ")
    plan.add_argument("--mode", default="Combined", choices=["Combined", "DroopOnly", "RegraspOnly"])
    plan.add_argument("--no-lift", action="store_true")
    plan.add_argument("--strict-roll", action="store_true")
    plan.add_argument("--verify", action="store_true", help="the server replays the plan in its physics check")
    plan.add_argument("--task-only", action="store_true", help="no motion")
    plan.add_argument("--nominal", action="store_true",
                      help="plan at the nominal figures, not over the whole uncertainty box")
    plan.add_argument("--deadline-ms", type=int, default=30_000)
    plan.add_argument("--json", action="store_true", help="print the whole result as JSON")
    plan.add_argument("--joint-trajectory", metavar="FILE", help="write the JointTrajectory as JSON here")
    for name in ("objects", "servers"):
        sub.add_parser(name).add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    if args.command == "plan" and args.scenario is None and (args.start is None or args.goal is None):
        ap.error("plan: give --scenario NAME, or --start and --goal")
    try:
        with Client(connect=args.connect, cell=args.cell, config=args.config, timeout=args.timeout) as c:
            if args.command == "objects":
                listing = c.objects()
                if args.json:
                    print(json.dumps(listing, indent=2))
                for o in [] if args.json else listing["objects"]:
                    print(f"{o['name']}: {o['grasps']} grasps, graph {o['graph']}")
                return 0
            if args.command == "servers":
                statuses = c.servers()
                if args.json:
                    print(json.dumps(statuses, indent=2))
                for s in [] if args.json else statuses:
                    print(f"{s['id']}: {s['workers']} workers, {s['in_flight']} in flight, "
                          f"{s['queued']} queued, {s['served']} served")
                return 0
            p = c.plan(
                scenario=args.scenario, object=args.object, start=args.start, goal=args.goal,
                mode=args.mode, lift=not args.no_lift, strict_roll=args.strict_roll,
                motion=not args.task_only, verify=args.verify, deadline_ms=args.deadline_ms,
                robust=not args.nominal,
            )
    except PlanError as e:
        if getattr(args, "json", False):
            print(json.dumps({"Err": {e.kind: e.detail}}))
        else:
            print(f"{e.kind}: {e.detail}", file=sys.stderr)
        return 1
    except NoReply as e:
        print(e, file=sys.stderr)
        return 2
    if args.joint_trajectory:
        with open(args.joint_trajectory, "w") as f:
            json.dump(p.joint_trajectory, f)
    if args.json:
        print(json.dumps({"Ok": p.raw}))
    else:
        print(f"{p.name} ({p.object}, {p.mode}): {' → '.join(p.primitives)}")
        print(f"{p.regrasps} regrasps, {p.droop_runs} droop runs, {p.points} points, {p.duration_s:.1f} s, "
              f"planned in {p.stats['total_ms']:.1f} ms")
        r = p.robustness
        print(f"{'robust' if r['robust'] else 'NOT ROBUST'}: margin {r['margin']:.2f} ({r['criterion']}) "
              f"over the uncertainty box, {r['level']} level")
    return 0


if __name__ == "__main__":
    sys.exit(main())
