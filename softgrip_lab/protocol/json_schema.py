"""The JSON Schema of the protocol language, as editors see protocol files.

Field values may be written as ``${name}`` parameter references, substituted before validation;
the schema therefore accepts a reference wherever a field of a step, object, measure or setting
takes a value (but not in ``parameters`` or ``sweep``, which are never substituted).
"""

from __future__ import annotations

from typing import Any

from pydantic import TypeAdapter

from softgrip_lab.protocol.models import RepeatBlock, protocol_model

PARAMETER_REF = {
    "type": "string",
    "pattern": r"^\s*\$\{[^}]+\}\s*$",
    "description": "A reference to a declared parameter, e.g. ${mu}, or an expression over "
    "parameters, e.g. ${2 * travel_mm}.",
}
NOT_SUBSTITUTED = ("Sweep", "SweepRange", "RepeatBlock", "RepeatBody")


DISCRIMINATORS = ("kind", "dist")
"""Tags of the tagged unions (step kinds, vary distributions): editors need them literal."""


def _allow_refs(definition: dict[str, Any]) -> None:
    """Let every property of one model definition (but a union tag) also be a parameter ref."""
    for name, prop in definition.get("properties", {}).items():
        if name not in DISCRIMINATORS:
            definition["properties"][name] = {"anyOf": [prop, {"$ref": "#/$defs/ParameterRef"}]}


def _add_blocks(schema: dict[str, Any]) -> None:
    """Let an item of ``steps`` (and of a block's ``steps``) be a ``repeat:`` block."""
    block = TypeAdapter(RepeatBlock).json_schema(ref_template="#/$defs/{model}", by_alias=True)
    schema["$defs"].update(block.pop("$defs", {}))
    schema["$defs"]["RepeatBlock"] = block
    items = schema["properties"]["steps"]["items"]
    # a block has no kind: the union is no longer tagged by it (an annotation editors may use)
    items.pop("discriminator", None)
    items["oneOf"] = [*items.get("oneOf", []), {"$ref": "#/$defs/RepeatBlock"}]
    schema["$defs"]["StepOrBlock"] = items
    schema["$defs"]["RepeatBody"]["properties"]["steps"]["items"] = {"$ref": "#/$defs/StepOrBlock"}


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
    _add_blocks(schema)
    schema["$defs"]["ParameterRef"] = PARAMETER_REF
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return schema
