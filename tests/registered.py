"""Test nodes registered for a fixture's scope only: ``with registered(TestGain): ...`` adds the
classes to the engine's registry and removes them afterwards, so no test module leaves a node
behind for the others (and importing a module registers nothing)."""

import contextlib

from trinodes.engine import registry


@contextlib.contextmanager
def registered(*classes):
    for cls in classes:
        assert registry.get(cls.op) is None, f"{cls.op!r} is registered already"
        registry.register(cls)
    try:
        yield classes
    finally:
        for cls in classes:
            registry.unregister(cls.op)
