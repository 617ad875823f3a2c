"""The Python client against a real repose server.

Run by ``tests/tests/python.rs`` (``cargo test --workspace``), which starts a
``repose-server`` process and passes its endpoint in ``REPOSE_CONNECT``. With
the ``jsonschema`` package installed (``.ci/run`` installs it), every answer is
also checked against the checked-in schemas of ``proto/schema/``.
"""

import json
import math
import os
import pathlib
import subprocess
import sys
import time
import unittest

from repose_client import Client, PlanError, pose

ENDPOINT = os.environ.get("REPOSE_CONNECT", "tcp/127.0.0.1:7447")
SCHEMAS = pathlib.Path(__file__).resolve().parents[3] / "proto" / "schema"

try:
    import jsonschema
except ImportError:  # the package itself needs only eclipse-zenoh
    jsonschema = None


def conforms(instance, schema_file):
    if jsonschema is None:
        return
    schema = json.loads((SCHEMAS / schema_file).read_text())
    jsonschema.Draft202012Validator(schema).validate(instance)


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.client = Client(connect=ENDPOINT, timeout=60.0)

    @classmethod
    def tearDownClass(cls):
        cls.client.close()

    def test_scenario(self):
        plan = self.client.plan(scenario="stick-two-transitions")
        conforms({"Ok": plan.raw}, "plan-reply.json")
        self.assertEqual(plan.droop_runs, 1)
        self.assertIn("droop", plan.primitives)
        # Robust by default: its least margin over the uncertainty box, and where.
        r = plan.robustness
        self.assertTrue(r["robust"])
        self.assertEqual(r["level"], "motion")
        self.assertGreaterEqual(r["margin"], 0.05)
        self.assertIn(r["criterion"], ["droops", "soft hold", "no jam", "firm slide", "lifted hold", "payload"])
        replay = plan.replay()
        self.assertEqual(replay["format"], "repose-replay/1")
        jt = plan.joint_trajectory
        self.assertEqual(len(jt["joint_names"]), 6)
        self.assertEqual(jt["joint_names"][0], "shoulder_pan_joint")
        times = [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in jt["points"]]
        self.assertTrue(all(b > a for a, b in zip(times, times[1:])), "times increase strictly")
        self.assertAlmostEqual(times[-1], plan.duration_s, places=6)

    def test_start_and_goal(self):
        # Lying in front of the arm across it (yaw 105°), to 8 cm further left at yaw 80°.
        c, s = math.cos(math.radians(52.5)), math.sin(math.radians(52.5))
        start = pose(0.324, -0.033, 0.016, c, 0.0, 0.0, s)
        c, s = math.cos(math.radians(40)), math.sin(math.radians(40))
        goal = pose(0.30, 0.05, 0.016, c, 0.0, 0.0, s)
        plan = self.client.plan(object="stick", start=start, goal=goal)
        conforms({"Ok": plan.raw}, "plan-reply.json")
        self.assertGreater(plan.points, 10)
        # The object ends where asked (the server's goal tolerance is 2 mm).
        end = plan.replay()["frames"][-1]["object"]["p"]
        self.assertLess(math.dist(end, goal["p"]), 0.002, end)

    def test_typed_errors(self):
        # Propped at 80° on one end: beyond what drooping reaches.
        a, r, l = math.radians(80), 0.016, 0.656
        z = l / 2 * math.sin(a) + r * math.cos(a)
        steep = pose(0.35, 0.0, z, math.cos(a / 2), 0.0, -math.sin(a / 2), 0.0)
        with self.assertRaises(PlanError) as e:
            self.client.plan(object="stick", start=pose(0.3, 0.0, 0.016), goal=steep)
        self.assertEqual(e.exception.kind, "GoalOutOfRange")
        self.assertIn("80°", e.exception.detail)
        with self.assertRaises(PlanError) as e:
            self.client.plan(object="piano", start=pose(0.3, 0, 0.016), goal=pose(0.3, 0, 0.016))
        self.assertEqual(e.exception.kind, "UnknownObject")
        conforms({"Err": {e.exception.kind: e.exception.detail}}, "plan-reply.json")

    def test_objects_and_servers(self):
        listing = self.client.objects()
        conforms(listing, "object-list.json")
        self.assertEqual(listing["cell"], "ur3-2f85")
        self.assertIn("stick", [o["name"] for o in listing["objects"]])
        servers = self.client.servers()
        self.assertEqual(len(servers), 1)
        conforms(servers[0], "server-status.json")
        self.assertGreaterEqual(servers[0]["workers"], 1)

    def test_asks_again_until_a_queryable_matches(self):
        # A cell no server serves yet: its listing appears 0.5 s after the first
        # ask, declared by another real session on the same server. A client
        # that gave up on the first empty reply would raise NoReply at once.
        import threading
        import zenoh
        from repose_client import NoReply

        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", json.dumps([ENDPOINT]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        late = zenoh.open(conf)
        listing = {"cell": "late-cell", "objects": []}

        def answer(query):
            query.reply(query.key_expr, json.dumps(listing).encode())

        declared = []
        timer = threading.Timer(0.5, lambda: declared.append(late.declare_queryable("repose/late-cell/objects", answer)))
        try:
            with Client(connect=ENDPOINT, cell="late-cell", timeout=10.0) as c:
                t = time.monotonic()
                timer.start()
                self.assertEqual(c.objects(), listing)
                self.assertGreater(time.monotonic() - t, 0.45)
            # Nothing ever answers: NoReply, once the whole timeout has passed.
            with Client(connect=ENDPOINT, cell="no-such-cell", timeout=0.6) as c:
                t = time.monotonic()
                with self.assertRaises(NoReply):
                    c.objects()
                self.assertGreater(time.monotonic() - t, 0.45)
        finally:
            timer.cancel()
            for q in declared:
                q.undeclare()
            late.close()

    def test_command_line(self):
        run = lambda *a: subprocess.run(
            [sys.executable, "-m", "repose_client", "--connect", ENDPOINT, *a],
            capture_output=True, text=True, timeout=120)
        out = run("plan", "--scenario", "stick-two-transitions", "--json")
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertEqual(json.loads(out.stdout)["Ok"]["droop_runs"], 1)
        out = run("plan", "--object", "stick", "--start", "0.324,-0.033,0.016,0.6087614,0,0,0.7933533",
                  "--goal", "0.30,0.05,0.016,0.7660444,0,0,0.6427876", "--task-only")
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertIn("regrasps", out.stdout)
        out = run("plan", "--object", "piano", "--start", "0.3,0,0.016,1,0,0,0", "--goal", "0.3,0,0.016,1,0,0,0")
        self.assertEqual(out.returncode, 1)
        self.assertTrue(out.stderr.startswith("UnknownObject:"), out.stderr)


if __name__ == "__main__":
    unittest.main()
