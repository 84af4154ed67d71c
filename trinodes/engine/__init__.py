"""
The engine
==========

Graph model and JSON (de)serialisation, validation, DAG execution and caching, node declarations
and the node registry. The engine knows nothing of any particular node.

Public API: :class:`Graph`, :class:`NodeDef`, :class:`Node`, :class:`ColorNode`,
:class:`Input`, :class:`Output`, :func:`register`, :class:`Executor`, :class:`RenderResult`,
the parameter types of :mod:`.params`, the kinds of :mod:`.kinds` and :func:`register_kind`.
"""

from .execute import Executor, RenderResult
from .graph import FORMAT_VERSION, Graph, NodeDef, parse_set
from .kinds import IMAGE, MASK, register_kind
from .node import ColorNode, Input, Node, Output, RenderContext
from .params import (
                     REQUIRED,
                     Bool,
                     Choice,
                     ColorSpace,
                     FilePath,
                     Float,
                     FloatOrList,
                     Int,
                     JSONValue,
                     Params,
                     String,
                     Vector,
)
from .registry import register

__all__ = [
    "Graph", "NodeDef", "FORMAT_VERSION", "parse_set", "Executor", "RenderResult",
    "Node", "ColorNode", "Input", "Output", "RenderContext", "register",
    "IMAGE", "MASK", "register_kind",
    "REQUIRED", "Bool", "Choice", "ColorSpace", "FilePath", "Float", "FloatOrList", "Int",
    "JSONValue", "Params", "String", "Vector",
]
