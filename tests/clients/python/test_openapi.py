#!/usr/bin/python3
"""The client against the served OpenAPI document (GET /api/v1/openapi.json of the real server):
every operation has a client method or a stated reason it has none (the tables below, which must
list exactly the document's operations: a new route fails this test until it is added), and every
dataclass of shiptwin.models has exactly the properties of its component schema, with its nested
dataclasses where the schema refers to another mirrored schema; likewise the TypedDicts of the
stream messages (every member of the ServerMessage oneOf)."""
import dataclasses
import typing
import unittest

from clienttest import Server, main, shiptwin
from shiptwin import models

# operationId -> the method that performs it.
METHODS = {
    "createTwin": "Client.create_twin",
    "putTwin": "Client.put_twin",  # also Twin.put
    "getTwin": "Twin.get",  # also Client.get_twin
    "patchTwin": "Twin.patch",
    "deleteTwin": "Twin.delete",
    "listTwins": "Client.list_twins",  # also iter_twins, twins
    "setHeading": "Twin.set_heading",
    "setSeaState": "Twin.set_sea_state",
    "setController": "Twin.set_controller",
    "pauseTwin": "Twin.pause",
    "resumeTwin": "Twin.resume",
    "resetTwin": "Twin.reset",
    "forkTwin": "Twin.fork",
    "forecastTwin": "Twin.forecast",
    "startPolar": "Twin.polar",
    "getJob": "Client.get_job",  # also wait_job
    "listJobs": "Client.list_jobs",
    "deleteJob": "Client.cancel_job",
    "getTelemetry": "Twin.telemetry",  # also telemetry_csv
    "getEvents": "Twin.events",
    "getTwinMetrics": "Twin.metrics",
    "postMeasurements": "Twin.send_measurements",
    "streamTwin": "Twin.stream",  # also astream
    "streamFleet": "Client.fleet_stream",  # also afleet_stream
    "streamTwinNmea": "Twin.nmea",
    "getNmeaInfo": "Client.nmea_info",
    "getSeaStates": "Client.sea_states",
    "getVersion": "Client.version",
    "getOpenApi": "Client.openapi",
    "livez": "Client.livez",
    "readyz": "Client.readyz",
    "getPrometheusMetrics": "Client.prometheus_metrics",
}

# operationId -> why the client has no method for it.
_SIGNALK = ("the Signal K v1 interface is for Signal K software (signalk-server, KIP, "
            "Freeboard-SK) and carries the same telemetry as the twin's own routes, which the "
            "client wraps; Client.request() reaches it when needed")
NO_METHOD = {
    "signalkDiscovery": _SIGNALK,
    "signalkModel": _SIGNALK,
    "signalkSelf": _SIGNALK,
    "signalkSources": _SIGNALK,
    "signalkVessels": _SIGNALK,
    "signalkVessel": _SIGNALK,
    "signalkVesselPath": _SIGNALK,
    "signalkStream": _SIGNALK,
    "signalkLogin": "answers 501 by design (Signal K login is not implemented; keys go in "
                    "Authorization: Bearer, which Client(api_key=...) sends)",
}

HTTP_METHODS = ("get", "put", "post", "patch", "delete")


def resolve(name):
    owner, attr = name.split(".")
    return getattr({"Client": shiptwin.Client, "Twin": shiptwin.Twin}[owner], attr, None)


class OpenApiCoverage(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with Server("--no-demo") as s:
            cls.doc = shiptwin.Client(s.base).openapi()

    def operations(self):
        ops = {}
        for path, item in self.doc["paths"].items():
            for m in HTTP_METHODS:
                if m in item:
                    ops[item[m]["operationId"]] = (m.upper(), path)
        return ops

    def test_every_operation_has_a_method_or_a_reason(self):
        ops = self.operations()
        self.assertGreaterEqual(len(ops), 30)
        self.assertFalse(set(METHODS) & set(NO_METHOD))
        missing = sorted(set(ops) - set(METHODS) - set(NO_METHOD))
        self.assertEqual(missing, [], "operations of the served document with neither a client "
                                      "method nor a reason: " + ", ".join(f"{o} {ops[o]}" for o in missing))
        stale = sorted((set(METHODS) | set(NO_METHOD)) - set(ops))
        self.assertEqual(stale, [], "tables name operations the document no longer has")
        for op, name in METHODS.items():
            fn = resolve(name)
            self.assertTrue(callable(fn), f"{op}: {name} does not exist")
            self.assertIn(op, fn.__doc__ or "", f"{name}'s docstring should name {op}")
        for op, why in NO_METHOD.items():
            self.assertGreater(len(why), 20, op)

    def test_dataclasses_match_component_schemas(self):
        schemas = self.doc["components"]["schemas"]
        by_schema = {v: k for k, v in models.SCHEMAS.items()}
        for cls, name in models.SCHEMAS.items():
            self.assertIn(name, schemas, f"{cls.__name__}: no schema {name} in the document")
            props = schemas[name].get("properties", {})
            fields = {f.name for f in dataclasses.fields(cls)} - {"extra"}
            self.assertEqual(sorted(fields - set(props)), [], f"{cls.__name__}: fields {name} lacks")
            self.assertEqual(sorted(set(props) - fields), [], f"{cls.__name__}: {name} properties "
                                                              "the dataclass lacks")
            hints = typing.get_type_hints(cls)
            for prop, sch in props.items():
                ref = sch.get("$ref") or (sch.get("items") or {}).get("$ref")
                target = by_schema.get((ref or "").rsplit("/", 1)[-1])
                if target is None:
                    continue
                self.assertIn(target.__name__, str(hints[prop]),
                              f"{cls.__name__}.{prop} should be {target.__name__} ({ref})")

    def test_message_typeddicts_match_component_schemas(self):
        schemas = self.doc["components"]["schemas"]
        for td, name in models.MESSAGE_SCHEMAS.items():
            props = schemas[name].get("properties", {})
            keys = set(td.__annotations__)
            self.assertEqual(sorted(keys ^ set(props)), [], f"{td.__name__} against {name}")
        # Every message of the stream's oneOf has its type here (Event as the dataclass).
        mirrored = set(models.MESSAGE_SCHEMAS.values()) | {"Event"}
        one_of = {r["$ref"].rsplit("/", 1)[-1] for r in schemas["ServerMessage"]["oneOf"]}
        self.assertEqual(sorted(one_of - mirrored), [])
        # The frozen binary frame's values are JSON frame fields of the same names.
        frame = schemas["TelemetryFrame"]["properties"]
        self.assertEqual([f for f in shiptwin.BINARY_FIELDS if f not in frame], [])

    def test_results_parse_the_live_answers(self):
        # A field the server sends that the dataclass does not know lands in .extra: none may.
        with Server("--no-demo") as s:
            c = shiptwin.Client(s.base)
            t = c.create_twin(id="oa", seed=1)
            m = c.create_twin(id="oa-m", source="measured")
            ack = m.send_measurements([{"t_s": 1, "phi_deg": 1}, {"t_s": 0.5}])
            results = [t.view, t.get(), m.get(), t.metrics(), t.forecast(5), c.version(),
                       c.nmea_info(), ack, *c.sea_states(), *t.events(), *ack.rejected,
                       t.fork(id="oa-f").view]
            self.assertTrue(ack.rejected)
            self.assertIsInstance(m.view.estimate, models.Estimate)
            self.assertIsInstance(t.view.metrics.window, models.MetricsBlock)

            def walk(obj):
                if isinstance(obj, models._Model):
                    self.assertEqual(obj.extra, {}, f"{type(obj).__name__} got unknown members")
                    for f in dataclasses.fields(obj):
                        if f.name != "extra":
                            walk(getattr(obj, f.name))
                elif isinstance(obj, list):
                    for x in obj:
                        walk(x)
            for r in results:
                walk(r)


if __name__ == "__main__":
    main()
