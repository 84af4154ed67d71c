"""
``trinodes schema``
===================

``trinodes schema [-o FILE]`` writes the JSON Schema (draft 2020-12) of graph files, generated
from the node declarations of the registry (:func:`trinodes.engine.schema.graph_schema`; plugins'
nodes included), to stdout or, atomically, to ``FILE``. With the built-in nodes it is the text of
the shipped ``trinodes/data/graph.schema.json``.

Public API: :func:`add_schema_args`, :func:`schema_text`, :func:`cmd_schema`.
"""

from __future__ import annotations

import json
import os
import sys

from ..engine.schema import graph_schema
from ..errors import TrinodesError
from ..files import atomic_write_text
from .options import EXIT_OK

__all__ = ["add_schema_args", "schema_text", "cmd_schema"]


def add_schema_args(parser) -> None:
    """Arguments of ``trinodes schema`` (the common flags are added by the command line)."""
    parser.add_argument("-o", "--output", metavar="FILE",
                        help="write the schema to FILE (default: stdout)")


def schema_text() -> str:
    """The schema as ``trinodes schema`` writes it: indent 2, a final newline.

    Examples
    --------
    >>> text = schema_text()
    >>> text.startswith("{") and text.endswith("}\\n")
    True
    """
    return json.dumps(graph_schema(), indent=2) + "\n"


def cmd_schema(args) -> int:
    text = schema_text()
    if args.output:
        folder = os.path.dirname(os.path.abspath(args.output))
        if not os.path.isdir(folder):
            raise TrinodesError(f"{args.output}: folder {folder} does not exist")
        atomic_write_text(args.output, text)
    else:
        sys.stdout.write(text)
    return EXIT_OK
