"""
``trinodes nodes``
==================

``trinodes nodes [OP ...] [--json]`` lists the available nodes (built-ins and plugins): each with
its category, the first sentence of its documentation, its ports and its parameters, in plain
text (reST literals shown bare) or as JSON.

Public API: :func:`add_nodes_args`, :func:`cmd_nodes`.
"""

from __future__ import annotations

import json

from ..engine import registry
from ..errors import Issue, ValidationError
from .options import EXIT_OK

__all__ = ["add_nodes_args", "cmd_nodes"]


def add_nodes_args(parser) -> None:
    """Arguments of ``trinodes nodes`` (the common flags are added by the command line)."""
    parser.add_argument("op", nargs="*", help="only these ops")
    parser.add_argument("--json", action="store_true", help="machine-readable output")


def cmd_nodes(args) -> int:
    classes = [registry.get(op) for op in registry.ops()]
    if args.op:
        classes = [c for c in classes if c.op in args.op]
        missing = set(args.op) - {c.op for c in classes}
        if missing:
            raise ValidationError([Issue("nodes", f"unknown op {m!r}") for m in sorted(missing)])
    if args.json:
        print(json.dumps([c.describe() for c in classes], indent=2, default=repr))
        return EXIT_OK
    for cls in classes:
        d = cls.describe()
        print(f"{d['op']}  [{d['category']}]")
        print(f"    {_summary(d['doc'])}")
        ins = ", ".join(f"{p['name']}:{p['kind']}{'?' if p['optional'] else ''}" for p in d["inputs"])
        outs = ", ".join(f"{p['name']}:{p['kind']}" for p in d["outputs"])
        print(f"    inputs: {ins or '-'}    outputs: {outs or '-'}")
        for p in d["params"]:
            default = "required" if p["required"] else f"default {json.dumps(p.get('default'), default=repr)}"
            choices = f" One of: {', '.join(p['choices'])}." if p.get("choices") else ""
            print(f"    - {p['name']} ({p['type']}, {default}): {_plain(p['doc'])}{choices}")
    return EXIT_OK


def _plain(text: str) -> str:
    """Docstring text for a terminal: reST literals shown bare."""
    return text.replace("``", "")


def _summary(doc: str) -> str:
    """The first sentence of a docstring's first paragraph, on one line."""
    paragraph = " ".join(doc.strip().split("\n\n")[0].split()) if doc else ""
    end = paragraph.find(". ")
    return _plain(paragraph if end < 0 else paragraph[:end + 1])
