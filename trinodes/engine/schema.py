"""
JSON Schema of graph files
==========================

A JSON Schema (draft 2020-12) of trinodes graph files, generated from the node declarations of the
registry, so editors and CI can check a graph file without trinodes: every op, its input ports and
its parameters with their types, ranges and choices. The schema checks structure only; colour
spaces, files and links between nodes are what ``trinodes validate`` adds.

A parameter whose value is exactly ``"${frame}"`` (or ``"${frame:04d}"``) takes the frame number
in a shot, so number parameters accept that text too.

Public API: :func:`graph_schema`, :data:`PARAM_SCHEMAS`, :data:`SCHEMA_ID`.

Examples
--------
>>> schema = graph_schema()
>>> schema["$schema"]
'https://json-schema.org/draft/2020-12/schema'
>>> "read" in schema["$defs"]["op"]["enum"]
True
"""

from __future__ import annotations

from . import registry
from .graph import FORMAT_VERSION

__all__ = ["graph_schema", "PARAM_SCHEMAS", "SCHEMA_ID"]

SCHEMA_ID = f"urn:trinodes:graph:{FORMAT_VERSION}"
"""The schema's ``$id`` (a name, not an address: nothing is fetched)."""

_FRAME_TEXT = {"type": "string", "pattern": r"^\$\{frame(:[^}]*)?\}$"}


def _number(d, kind="number"):
    schema = {"type": kind}
    if d.get("min") is not None:
        schema["minimum"] = d["min"]
    if d.get("max") is not None:
        schema["maximum"] = d["max"]
    return {"anyOf": [schema, _FRAME_TEXT] + ([{"enum": d["allow"]}] if d.get("allow") else [])}


def _vector(d):
    schema = {"type": "array", "items": {"type": "number"}, "minItems": 1}
    if d.get("length"):
        schema["minItems"] = schema["maxItems"] = d["length"]
    return schema


def _number_or_list(d):
    one = _number(d)
    return {"anyOf": [one, {"type": "array", "items": one, "minItems": 1}]}


#: Parameter type name (``Param.type_name``) -> function from its description to its schema.
PARAM_SCHEMAS = {
    "number": _number,
    "integer": lambda d: _number(d, "integer"),
    "boolean": lambda d: {"type": "boolean"},
    "string": lambda d: {"type": "string"},
    "choice": lambda d: {"enum": list(d["choices"])},
    "vector": _vector,
    "number or list": _number_or_list,
    "colorspace": lambda d: {"type": ["string", "null"]},
    "path": lambda d: {"type": ["string", "null"]},
    "json": lambda d: {},
}


def _param_schema(d: dict) -> dict:
    schema = dict(PARAM_SCHEMAS.get(d["type"], lambda _: {})(d))
    if d.get("doc"):
        schema["description"] = d["doc"]
    return schema


def _node_schema(cls) -> dict:
    d = cls.describe()
    params = {p["name"]: _param_schema(p) for p in d["params"]}
    required = [p["name"] for p in d["params"] if p["required"]]
    param_object = {"type": "object", "properties": params, "additionalProperties": False}
    node = {
        "description": d["doc"].split("\n\n")[0],
        "properties": {
            "op": {"const": cls.op},
            "inputs": {"type": "object", "additionalProperties": False,
                       "properties": {i["name"]: {"type": "string", "minLength": 1}
                                      for i in d["inputs"]}},
            "params": param_object,
        },
    }
    if required:
        node["required"] = ["params"]
        param_object["required"] = required
    return node


def graph_schema() -> dict:
    """The JSON Schema of graph files for the ops registered now (built-ins and plugins)."""
    ops = sorted(registry.ops())
    per_op = [{"if": {"properties": {"op": {"const": op}}, "required": ["op"]},
               "then": _node_schema(registry.get(op))} for op in ops]
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        "title": "trinodes graph file",
        "description": "A trinodes node graph (format version 1): nodes with an op, inputs "
                       "naming other nodes and parameters; generated from the node declarations.",
        "type": "object",
        "required": ["trinodes_graph", "nodes"],
        "properties": {
            "trinodes_graph": {"const": FORMAT_VERSION},
            "color": {
                "type": "object",
                "additionalProperties": False,
                "properties": {
                    "config": {"type": "string", "minLength": 1},
                    "working_space": {"type": "string", "minLength": 1},
                    "context": {"type": "object", "additionalProperties": {"type": "string"}},
                },
            },
            "nodes": {
                "type": "object",
                "propertyNames": {"pattern": r"^[A-Za-z_][A-Za-z0-9_\-]*$"},
                "additionalProperties": {"$ref": "#/$defs/node"},
            },
        },
        "$defs": {
            "op": {"enum": ops},
            "node": {
                "type": "object",
                "required": ["op"],
                "additionalProperties": False,
                "properties": {
                    "op": {"$ref": "#/$defs/op"},
                    "inputs": {"type": "object"},
                    "params": {"type": "object"},
                    "meta": {"type": "object"},
                },
                "allOf": per_op,
            },
        },
    }
