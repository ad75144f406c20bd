"""The JSON Schema of the protocol language, as editors see protocol files.

Field values may be written as ``${name}`` parameter references, substituted before validation;
the schema therefore accepts a reference wherever a field of a step, object, measure or setting
takes a value (but not in ``parameters`` or ``sweep``, which are never substituted).
"""

from __future__ import annotations

from typing import Any

from softgrip_lab.protocol.models import protocol_model

PARAMETER_REF = {
    "type": "string",
    "pattern": r"^\$\{\s*[A-Za-z_][A-Za-z0-9_]*\s*\}$",
    "description": "A reference to a declared parameter, e.g. ${mu}.",
}
NOT_SUBSTITUTED = ("Sweep", "SweepRange")


DISCRIMINATORS = ("kind", "dist")
"""Tags of the tagged unions (step kinds, vary distributions): editors need them literal."""


def _allow_refs(definition: dict[str, Any]) -> None:
    """Let every property of one model definition (but a union tag) also be a parameter ref."""
    for name, prop in definition.get("properties", {}).items():
        if name not in DISCRIMINATORS:
            definition["properties"][name] = {"anyOf": [prop, {"$ref": "#/$defs/ParameterRef"}]}


def protocol_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a protocol file, generated from the models."""
    schema = protocol_model().model_json_schema(by_alias=True)
    for name, definition in schema.get("$defs", {}).items():
        if name not in NOT_SUBSTITUTED:
            _allow_refs(definition)
    for top in ("description", "object", "fingers", "controller", "measures"):
        if top in schema["properties"]:
            schema["properties"][top] = {
                "anyOf": [schema["properties"][top], {"$ref": "#/$defs/ParameterRef"}]
            }
    schema["$defs"]["ParameterRef"] = PARAMETER_REF
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return schema
