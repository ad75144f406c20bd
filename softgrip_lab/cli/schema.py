"""``sglab schema``: the JSON Schema of the protocol language."""

from __future__ import annotations

import json

import click


@click.command("schema")
def command() -> None:
    """Print the JSON Schema of the protocol language (for editor completion)."""
    from softgrip_lab.protocol.json_schema import protocol_json_schema

    click.echo(json.dumps(protocol_json_schema(), indent=2))
