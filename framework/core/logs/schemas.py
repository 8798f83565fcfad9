"""The MCAP topics of a run log, which RunLog array each message field carries, and their
JSON schemas (jsonschema, as Foxglove reads them).

Every per-tick topic has one message per control tick with the tick's time ``t`` (s); the
message's log_time is that time in ns. Vectors are in the robot's declared coordinate order
(meta "coordinates"); commands in the order of meta "actuated".
"""

from __future__ import annotations

import json

# topic -> (schema name, {field: RunLog array}); "t" is in every per-tick message.
TICK_TOPICS = {
    "/measurement": ("biped_adrc.Measurement", {
        "q": "y", "flags": "flags", "true_q": "q_true", "true_v": "v_true", "tip_forces": "tip_forces",
        "tip_positions": "tip_positions"}),
    "/estimate": ("biped_adrc.Estimate", {"q": "q_hat", "v": "v_hat", "rho": "rho_hat"}),
    "/reference": ("biped_adrc.Reference", {"q": "q_ref", "v": "v_ref", "a": "a_ref"}),
    "/command": ("biped_adrc.Command", {"u_cmd": "u_cmd", "u": "u"}),
}
EVENTS_TOPIC = "/events"
COUNTERS_TOPIC = "/transport/counters"

_DESCRIPTIONS = {
    "q_hat": "q-hat, the observer's position estimate (eq. 12)",
    "v_hat": "v-hat, the observer's velocity estimate (eq. 12)",
    "rho_hat": "rho0-hat, the estimated lumped disturbance f + xi (eq. 12); null if not estimated",
    "y": "measured positions y = q (output feedback)",
    "q_true": "true positions (simulation only; null on hardware)",
    "v_true": "true velocities (simulation only; null on hardware)",
    "tip_forces": "world-frame contact force of each tip, N (rows: meta tip order); null if unknown",
    "tip_positions": "world position of each tip, m (rows: meta tip order; simulation only, null on hardware)",
    "flags": "bit 1: the measurement had NaN and the last finite one was held",
    "q_ref": "q*, the reference positions (eq. 14)",
    "v_ref": "v*, the reference velocities",
    "a_ref": "s(x*), the reference accelerations (eq. 14)",
    "u_cmd": "the controller's command (eq. 13), before saturation",
    "u": "the command applied after saturation (what the observer is fed)",
}

_NUMBER = {"type": ["number", "null", "string"],
           "description": "null = NaN; the strings 'Infinity' / '-Infinity' for infinite values"}


def _array(shape: list[int]) -> dict:
    schema = _NUMBER
    for size in reversed(shape):
        schema = {"type": "array", "items": schema, "minItems": size, "maxItems": size}
    return schema


def tick_schema(topic: str, columns: dict, names: list[str]) -> dict:
    """The JSON schema of one per-tick topic; ``columns``: RunLog array -> {"dtype", "shape"}."""
    title, fields = TICK_TOPICS[topic]
    props = {"t": {"type": "number", "description": "time of the tick, s"}}
    for field, key in fields.items():
        col = columns[key]
        schema = {"type": "integer"} if col["dtype"][1] in "iu" else _array(col["shape"])
        props[field] = {**schema, "description": _DESCRIPTIONS.get(key, key)}
    order = ", ".join(names)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, "type": "object",
            "description": f"vectors in the coordinate order {order}", "properties": props,
            "required": ["t", *fields]}


EVENT_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema", "title": "biped_adrc.Event", "type": "object",
    "description": "something that happened in the run: nan_measurement, safe_stop, diverged, aborted",
    "properties": {"t": {"type": "number"}, "kind": {"type": "string"}, "detail": {"type": "string"}},
    "required": ["t", "kind", "detail"]}


def counters_schema(names: list[str]) -> dict:
    props = {"t": {"type": "number", "description": "time of the last tick before the sample, s"}}
    props.update({name: {"type": "integer"} for name in names})
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "biped_adrc.TransportCounters",
            "type": "object", "description": "the transport's cumulative counters, sampled at each log flush",
            "properties": props, "required": ["t", *names]}


def encoded(schema: dict) -> bytes:
    return json.dumps(schema).encode()
