#!/usr/bin/python3
"""Every answer of a scripted session validates against the OpenAPI document the server serves.

The session calls every route of /api/v1/openapi.json (successes and the documented error
statuses) and reads every kind of stream message over WebSocket (per-twin and fleet streams:
hello, telemetry, event, gap, error, pong). Each JSON body is validated with jsonschema (Debian
python3-jsonschema) against the schema the document gives for that path, method, status and
content type; each stream message against the 101 answer's schema. The document is OpenAPI 3.0,
so its schemas are converted for a JSON Schema (draft 7) validator: `nullable: true` adds null to
the type (and to an enum), a boolean `exclusiveMinimum`/`exclusiveMaximum` becomes the numeric
form, and every response object schema that lists its properties without saying
`additionalProperties` gets `additionalProperties: false`, so an undocumented field fails. A
status or content type the operation does not document fails too. All violations are collected
and listed before the test fails, so one run shows every field off the document.
"""
import asyncio
import copy
import http.client
import json
import sys
import time
import unittest

import jsonschema

from harness import Server, connect, main, recv_json, recv_until, run

SCHEMA_REF = "#/components/schemas/"


def convert(schema, close_objects):
    """OpenAPI 3.0 schema object -> JSON Schema draft 7 (see the module docstring)."""
    if isinstance(schema, list):
        return [convert(s, close_objects) for s in schema]
    if not isinstance(schema, dict):
        return schema
    s = {k: convert(v, close_objects) if k in ("items", "additionalProperties", "allOf", "oneOf",
                                                "anyOf", "not")
         else v for k, v in schema.items()}
    if "properties" in schema:
        s["properties"] = {k: convert(v, close_objects) for k, v in schema["properties"].items()}
    for bound, exclusive in (("minimum", "exclusiveMinimum"), ("maximum", "exclusiveMaximum")):
        if isinstance(s.get(exclusive), bool):
            if s.pop(exclusive) and bound in s:
                s[exclusive] = s.pop(bound)
    if s.pop("nullable", False):
        if "$ref" in s:
            s = {"anyOf": [{"$ref": s.pop("$ref")}, {"type": "null"}], **s}
        if "type" in s:
            s["type"] = [s["type"], "null"] if isinstance(s["type"], str) else s["type"] + ["null"]
        if "enum" in s and None not in s["enum"]:
            s["enum"] = s["enum"] + [None]
    if close_objects and "properties" in s and "additionalProperties" not in s:
        s["additionalProperties"] = False
    return s


class Contract:
    """The served document, converted, and the violations found against it."""

    def __init__(self, document):
        self.document = document
        schemas = document["components"]["schemas"]
        self.root = {"components": {"schemas": {k: convert(v, True) for k, v in schemas.items()}}}
        self.resolver = jsonschema.RefResolver("", self.root)
        self.checked = 0
        self.violations = []  # (where, message)

    def validate(self, where, schema, instance):
        self.checked += 1
        validator = jsonschema.Draft7Validator(convert(schema, True), resolver=self.resolver)
        for error in sorted(validator.iter_errors(instance), key=lambda e: list(e.path)):
            self.violations.append((where, describe(error)))

    def response(self, method, template, status, content_type, body):
        where = f"{method} {template} {status}"
        op = self.document["paths"].get(template, {}).get(method.lower())
        if op is None:
            self.violations.append((where, "operation not in the document"))
            return
        answer = op["responses"].get(str(status)) or op["responses"].get("default")
        if answer is None:
            self.violations.append((where, f"status {status} not documented "
                                           f"(documented: {sorted(op['responses'])})"))
            return
        content = answer.get("content") or {}
        if not content:
            if body:
                self.violations.append((where, f"a body where none is documented: {body[:80]!r}"))
            return
        media = (content_type or "").split(";")[0].strip()
        key = next((k for k in content if k.split(";")[0].strip() == media), None)
        if key is None:
            self.violations.append((where, f"content type {content_type!r} not documented "
                                           f"(documented: {sorted(content)})"))
            return
        schema = content[key].get("schema")
        if media.endswith("json") and schema is not None:
            self.validate(where, schema, json.loads(body))
        else:
            self.checked += 1

    def stream_message(self, template, message):
        answer = self.document["paths"][template]["get"]["responses"]["101"]
        schema = answer["content"]["application/json"]["schema"]
        where = f"stream {template} {message.get('type')}"
        before = len(self.violations)
        self.validate(where, schema, message)
        if len(self.violations) > before:
            # oneOf only says "no branch matched"; the branch of this message's type says why.
            del self.violations[before:]
            name = {"hello": "HelloMessage", "telemetry": "TelemetryFrame", "event": "Event",
                    "gap": "GapMessage", "error": "ErrorMessage",
                    "pong": "PongMessage"}.get(message.get("type"))
            if name is None:
                self.violations.append((where, f"unknown message type {message.get('type')!r}"))
            else:
                self.checked -= 1
                self.validate(where, {"$ref": SCHEMA_REF + name}, message)
                if len(self.violations) == before:
                    self.violations.append((where, "matches its type's schema but not exactly "
                                                   "one ServerMessage branch"))


def describe(error):
    path = "/" + "/".join(str(p) for p in error.absolute_path)
    if error.validator == "additionalProperties" and error.validator_value is False:
        return f"{path}: undocumented field(s): {error.message.split('(')[-1].rstrip(')')}"
    return f"{path}: {error.message[:200]}"


class ContractTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = Server("--no-demo", "--history-s", "2", "--max-twins", "50")
        status, headers, body = cls.s.request("GET", "/api/v1/openapi.json")
        assert status == 200, status
        cls.contract = Contract(json.loads(body))
        cls.contract.response("GET", "/api/v1/openapi.json", status, headers.get("content-type"),
                              body)

    @classmethod
    def tearDownClass(cls):
        cls.s.stop()

    def call(self, method, template, expect, body=None, headers=None, query="", **params):
        path = template.format(**params) + query
        status, hdrs, data = self.s.request(method, path, body, headers)
        self.assertEqual(status, expect, f"{method} {path}: {data[:300]!r}")
        self.contract.response(method, template, status, hdrs.get("content-type"), data)
        return json.loads(data) if data and "json" in hdrs.get("content-type", "") else data

    def test_a_scripted_session_stays_on_the_document(self):
        c = self.call
        twins, twin = "/api/v1/twins", "/api/v1/twins/{id}"
        # Probes, metrics, version.
        c("GET", "/livez", 200)
        c("GET", "/readyz", 200)
        c("GET", "/metrics", 200)
        c("GET", "/api/v1/version", 200)
        self.assertIsNone(c("GET", "/api/v1/nmea", 200)["tcp"])  # no --nmea-port here
        presets = c("GET", "/api/v1/sea-states", 200)["items"]
        self.assertEqual([p["sea_state"] for p in presets], list(range(len(presets))))
        # Create, read, list, change.
        a = c("POST", twins, 201, {"name": "contract", "seed": 3, "telemetry_hz": 10,
                                   "sea": {"sea_state": 5, "encounter_angle_deg": 90}})["id"]
        c("POST", twins, 201, {})
        c("PUT", twin, 201, {"seed": 4, "name": "b"}, id="contract-b")
        c("PUT", twin, 200, {"seed": 4, "name": "b"}, id="contract-b")
        c("GET", twins, 200)
        c("GET", twins, 200, query="?limit=1")
        c("GET", twin, 200, id=a)
        c("PATCH", twin, 200, {"name": "renamed", "time_scale": 2},
          headers={"Content-Type": "application/merge-patch+json"}, id=a)
        c("PUT", twin + "/heading", 200, {"setpoint_deg": 10}, id=a)
        c("PUT", twin + "/sea-state", 200, {"sea_state": 4, "encounter_angle_deg": 45}, id=a)
        c("PUT", twin + "/sea-state", 200, {"hs_m": 2.0, "t1_s": 7.9,
                                            "encounter_mode": "follows_heading"}, id=a)
        c("PUT", twin + "/controller", 200, {"mode": "baseline", "baseline": {"k_psi": 1.1}},
          id=a)
        c("PUT", twin + "/controller", 200, {"mode": "vsc"}, id=a)
        time.sleep(1.0)
        c("POST", twin + "/pause", 200, id=a)
        c("POST", twin + "/resume", 200, id=a)
        fork = c("POST", twin + "/fork", 201, {"id": "contract-fork", "changes": {
            "controller": {"mode": "off"}, "speed_mps": 6}}, id=a)["id"]
        c("POST", twin + "/fork", 201, {}, id=a)
        c("POST", twin + "/forecast", 200, {"horizon_s": 5}, id=a)
        c("POST", twin + "/forecast", 200, {"horizon_s": 2, "include_trajectory": True,
                                            "output_interval_s": 0.5,
                                            "changes": {"sea": {"sea_state": 6}}}, id=a)
        # An ensemble's answer adds `horizon` and `ensemble` (the schema's Ensemble).
        ens = c("POST", twin + "/forecast", 200, {"horizon_s": 2, "ensemble": 3}, id=a)
        self.assertEqual(ens["ensemble"]["n"], 3)
        c("POST", twin + "/forecast", 422, {"horizon_s": 2, "ensemble": 0}, id=a)
        # A polar job: queued, listed, done with its result; a second one cancelled, forgotten.
        jobs, job = "/api/v1/jobs", "/api/v1/jobs/{job}"
        small = {"headings_deg": [0, 180], "speeds_mps": [5], "horizon_s": 5, "seeds": 2,
                 "criteria": {"roll_rms_deg": 4, "fin_force_max_n": 1e5}}
        polar = c("POST", twin + "/polar", 202, small, id=a)["id"]
        c("GET", jobs, 200)
        deadline = time.monotonic() + 60
        while c("GET", job, 200, job=polar)["status"] != "done":
            self.assertLess(time.monotonic(), deadline)
            time.sleep(0.1)
        c("DELETE", job, 204, job=polar)
        long = c("POST", twin + "/polar", 202, {"horizon_s": 3600, "seeds": 2,
                                                "heading_step_deg": 90,
                                                "criteria": {"roll_rms_deg": 4}}, id=a)["id"]
        c("DELETE", job, 200, job=long)
        c("GET", job, 200, job=long)
        c("GET", job, 404, job="j-000000000000")
        c("POST", twin + "/polar", 422, {"controller": "off"}, id=a)
        c("GET", twin + "/telemetry", 200, id=a)
        c("GET", twin + "/telemetry", 200, query="?last_s=1&format=csv", id=a)
        c("GET", twin + "/events", 200, id=a)
        c("GET", twin + "/metrics", 200, id=a)
        c("POST", twin + "/reset", 200, id=a)
        # Error answers: each a problem body under a documented status.
        c("POST", twins, 400, "{not json", headers={"Content-Type": "application/json"})
        c("POST", twins, 422, {"speed_mps": 99, "bogus": 1})
        c("POST", twins, 415, "{}", headers={"Content-Type": "text/plain"})
        c("POST", twins, 413, {"name": "x" * 70000})
        c("POST", twins, 409, {"id": "contract-b"})
        c("PUT", twin, 409, {"seed": 5}, id="contract-b")
        c("GET", twins, 422, query="?limit=0")
        c("GET", twin, 404, id="nope")
        c("PUT", twin + "/heading", 422, {"setpoint_deg": 500}, id=a)
        c("PUT", twin + "/heading", 400, {"setpoint_deg": "north"}, id=a)
        c("POST", twin + "/forecast", 422, {"horizon_s": 0}, id=a)
        c("GET", twin + "/telemetry", 422, query="?format=xml", id=a)
        faulted = c("POST", twins, 201, {"initial_state": {"v_mps": 1e200}})["id"]
        deadline = time.monotonic() + 10
        while c("GET", twin, 200, id=faulted)["status"] != "faulted":
            self.assertLess(time.monotonic(), deadline)
            time.sleep(0.05)
        c("POST", twin + "/pause", 409, id=faulted)
        c("POST", twin + "/forecast", 409, {"horizon_s": 1}, id=faulted)
        c("GET", "/api/v1/twins/{id}/stream", 426, id=a)
        c("GET", twin + "/nmea", 422, query="?hz=0", id=a)
        c("GET", twin + "/nmea", 400, query="?hz=fast", id=a)
        c("GET", twin + "/nmea", 404, id="nope")
        self.nmea_answer(a)
        c("DELETE", twin, 204, id=fork)
        c("DELETE", twin, 404, id=fork)
        # Signal K (docs/api.md "Signal K"): no demo twin here, so self is absent (404).
        vessel, deep = "/signalk/v1/api/vessels/{vessel}", "/signalk/v1/api/vessels/{vessel}/{path}"
        c("GET", "/signalk", 200)
        c("GET", "/signalk/v1/api/", 200)
        key = next(iter(c("GET", "/signalk/v1/api/vessels", 200)))
        c("GET", vessel, 200, vessel=key)
        for path in ("navigation", "navigation/headingTrue", "navigation/position/value",
                     "shiptwin/fins/force/meta"):
            c("GET", deep, 200, vessel=key, path=path)
        c("GET", deep, 404, vessel=key, path="navigation/nothing")
        c("GET", vessel, 404, vessel="self")
        c("GET", vessel, 404, vessel="urn:mrn:signalk:uuid:00000000-0000-5000-8000-000000000000")
        c("GET", "/signalk/v1/api/self", 200)
        c("GET", "/signalk/v1/api/sources", 200)
        c("POST", "/signalk/v1/auth/login", 501, {})
        c("GET", "/signalk/v1/stream", 426)
        self.signalk_session()
        self.stream_session(a)
        self.report()

    def signalk_session(self):
        template = "/signalk/v1/stream"

        async def go():
            async with connect(f"{self.s.ws_base}{template}?subscribe=all") as ws:
                for _ in range(8):  # hello, meta deltas, deltas
                    self.contract.stream_message(template, await recv_json(ws))
                await ws.send("not json")
                await ws.send(json.dumps({"requestId": "q", "get": {"path": "*"}}))
                for _ in range(2):
                    msg, skipped = await recv_until(ws, lambda m: "statusCode" in m)
                    for m in skipped + [msg]:
                        self.contract.stream_message(template, m)
        run(go(), timeout=60)

    def test_the_validator_refuses_what_the_document_does_not_say(self):
        view = self.s.json("POST", "/api/v1/twins", {"seed": 12}, expect=201)[2]
        probe = Contract(self.contract.document)
        ref = {"$ref": SCHEMA_REF + "TwinView"}
        probe.validate("as served", ref, view)
        self.assertEqual(probe.violations, [])
        bad = copy.deepcopy(view)
        bad["state"]["undocumented_deg"] = 1.0  # a field the document does not list
        bad["t_s"] = "soon"  # a wrong type
        bad["fault_reason"] = None  # nullable: allowed
        bad["limits"]["rudder_max_deg"] = None  # nullable number: allowed
        probe.validate("mutated", ref, bad)
        self.assertEqual(len(probe.violations), 2, probe.violations)
        self.assertIn("undocumented_deg", probe.violations[0][1] + probe.violations[1][1])
        # Boolean exclusiveMinimum of 3.0 became the numeric form: horizon_s > 0.
        request = {"$ref": SCHEMA_REF + "ForecastRequest"}
        probe.violations.clear()
        probe.validate("horizon 0", request, {"horizon_s": 0})
        probe.validate("horizon 0.1", request, {"horizon_s": 0.1})
        self.assertEqual([w for w, _ in probe.violations], ["horizon 0"])

    def nmea_answer(self, tid):
        """The NMEA stream's 200 (it never ends by itself): its head and first sentences."""
        template = "/api/v1/twins/{id}/nmea"
        conn = http.client.HTTPConnection("127.0.0.1", self.s.port, timeout=10)
        try:
            conn.request("GET", template.format(id=tid) + "?hz=5")
            r = conn.getresponse()
            self.assertEqual(r.status, 200)
            data = r.read(64)
            self.assertTrue(data.startswith(b"$GPRMC,"), data)
            self.contract.response("GET", template, r.status, r.getheader("content-type"), data)
        finally:
            conn.close()

    def stream_session(self, tid):
        per_twin = "/api/v1/twins/{id}/stream"
        fleet = "/api/v1/stream"
        seen = set()

        def check(template, msg):
            seen.add(msg.get("type"))
            self.contract.stream_message(template, msg)

        async def go():
            victim = self.s.create({"seed": 8, "telemetry_hz": 10})["id"]
            async with connect(f"{self.s.ws_base}{per_twin.format(id=tid)}") as ws:
                check(per_twin, await recv_json(ws))  # hello
                for _ in range(3):
                    check(per_twin, await recv_json(ws))  # telemetry
                self.s.json("PUT", f"/api/v1/twins/{tid}/heading", {"setpoint_deg": -5},
                            expect=200)
                msg, skipped = await recv_until(ws, lambda m: m["type"] == "event")
                for m in skipped + [msg]:
                    check(per_twin, m)
                await ws.send(json.dumps({"op": "ping"}))
                msg, skipped = await recv_until(ws, lambda m: m["type"] == "pong")
                for m in skipped + [msg]:
                    check(per_twin, m)
                await ws.send(json.dumps({"op": "set_rate", "hz": 1000}))
                msg, skipped = await recv_until(ws, lambda m: m["type"] == "error")
                for m in skipped + [msg]:
                    check(per_twin, m)
                # The history holds 2 simulated seconds (20 frames at 10 Hz): once the twin is
                # past seq 40, seq 2 onwards are gone and a resume from 1 starts with a gap.
                deadline = time.monotonic() + 60
                while self.s.json("GET", f"/api/v1/twins/{tid}", expect=200)[2]["seq"] < 40:
                    self.assertLess(time.monotonic(), deadline)
                    await asyncio.sleep(0.1)
                await ws.send(json.dumps({"op": "resume", "since_seq": 1}))
                msg, skipped = await recv_until(ws, lambda m: m["type"] == "gap")
                for m in skipped + [msg]:
                    check(per_twin, m)
                for _ in range(5):
                    check(per_twin, await recv_json(ws))
            async with connect(f"{self.s.ws_base}{fleet}") as ws:
                check(fleet, await recv_json(ws))  # hello without a twin
                await ws.send(json.dumps({"op": "subscribe", "twins": [tid, victim], "hz": 5}))
                for _ in range(6):
                    check(fleet, await recv_json(ws))
                await ws.send(json.dumps({"op": "subscribe", "twins": ["no-such-twin"]}))
                msg, skipped = await recv_until(ws, lambda m: m["type"] == "error")
                for m in skipped + [msg]:
                    check(fleet, m)
                self.s.json("DELETE", f"/api/v1/twins/{victim}", expect=204)
                msg, skipped = await recv_until(
                    ws, lambda m: m["type"] == "event" and m["kind"] == "deleted")
                for m in skipped + [msg]:
                    check(fleet, m)
                await ws.send(json.dumps({"op": "unsubscribe", "twins": [tid]}))
                await ws.send(json.dumps({"op": "ping"}))
                msg, skipped = await recv_until(ws, lambda m: m["type"] == "pong")
                for m in skipped + [msg]:
                    check(fleet, m)

        run(go(), timeout=90)
        self.assertEqual(seen, {"hello", "telemetry", "event", "gap", "error", "pong"})

    def report(self):
        v = self.contract.violations
        kinds = {}
        for where, message in v:
            kinds.setdefault(message, set()).add(where)
        print(f"contract: {self.contract.checked} answers and messages validated, {len(v)} "
              f"violations, {len(kinds)} distinct", file=sys.stderr)
        for message, wheres in sorted(kinds.items()):
            print(f"  {message}\n      at {', '.join(sorted(wheres))}", file=sys.stderr)
        self.assertEqual(v, [])


if __name__ == "__main__":
    main()
