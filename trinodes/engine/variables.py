"""
Variables in parameters
=======================

``${NAME}`` in a string parameter (also inside lists and objects) expands, once, when a graph
is loaded: from the graph's OCIO context variables (``color.context``, then ``--ocio-context``
over them), else from the environment, else from the defaults the OCIO config declares for its
environment variables (its ``environment:`` section, as OCIO itself falls back). An unresolved
name is a validation error at the parameter's location; ``$${`` writes a literal ``${``;
``${frame}`` (and ``${frame:04d}``) is left for each frame's render
(:mod:`trinodes.sequence.substitute`).

Public API: :func:`expand_variables`, :func:`expand_text`.

Examples
--------
>>> expand_text("renders/${SHOT}/${frame}.exr", {"SHOT": "sh010"}, {})
('renders/sh010/${frame}.exr', [])
>>> expand_text("cost: $${X}", {}, {})
('cost: ${X}', [])
"""

from __future__ import annotations

import os
import re

from ..errors import Issue, ValidationError

__all__ = ["expand_text", "expand_variables"]

_TOKEN = re.compile(r"\$\$\{|\$\{(frame(?::[^}]*)?)\}|\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


def expand_text(text: str, context: dict, env) -> tuple:
    """``(expanded text, unresolved names)`` of one string."""
    missing = []

    def replace(match):
        if match.group(0) == "$${":
            return "${"
        if match.group(1):
            return match.group(0)
        name = match.group(2)
        if name in context:
            return str(context[name])
        if name in env:
            return env[name]
        missing.append(name)
        return match.group(0)

    return _TOKEN.sub(replace, text), missing


def _expand(value, context, env, where, issues):
    if isinstance(value, str):
        text, missing = expand_text(value, context, env)
        issues += [Issue(where, f"unresolved ${{{name}}}: not an OCIO context variable "
                                "(color.context, --ocio-context) nor an environment variable")
                   for name in missing]
        return text
    if isinstance(value, list):
        return [_expand(v, context, env, f"{where}/{i}", issues) for i, v in enumerate(value)]
    if isinstance(value, dict):
        return {k: _expand(v, context, env, f"{where}/{k}", issues) for k, v in value.items()}
    return value


def expand_variables(graph, context_vars=None, env=os.environ, defaults=None):
    """A copy of ``graph`` with ``${NAME}`` expanded in every parameter.

    Parameters
    ----------
    graph : Graph
        The graph as loaded (``--set`` overrides applied).
    context_vars : dict
        ``--ocio-context`` variables; they win over the graph's ``color.context``.
    env
        The environment, searched after the context.
    defaults : dict
        The config's declared defaults of its environment variables, searched last.

    Raises
    ------
    ValidationError
        Every unresolved name, at its parameter's location.
    """
    context = dict(graph.color.get("context", {}) or {})
    context.update(context_vars or {})
    env = {**(defaults or {}), **env}
    g = graph.copy()
    issues = []
    for name, node in g.nodes.items():
        node.params = {key: _expand(value, context, env, f"/nodes/{name}/params/{key}", issues)
                       for key, value in node.params.items()}
    if issues:
        raise ValidationError(issues, graph.path)
    return g
