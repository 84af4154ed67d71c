"""Test nodes for the cluster tests, registered by the tests that use them (:data:`NODES`) and,
as a Dask preload (:func:`dask_setup`), in every worker, including workers restarted after a kill.

- ``test_sleep``: the identity, after ``seconds`` of sleep (a frame long enough to kill a worker
  in the middle of it).
- ``test_flaky``: the identity, except that the first try of each frame raises RuntimeError (it
  leaves a marker file in ``folder``), as a lost connection or a bug would.
"""

import os
import time

from trinodes.engine import ColorNode, Float, String, register


class TestSleep(ColorNode):
    """Pass colour through after sleeping ``seconds``."""

    op = "test_sleep"
    params = (Float("seconds", 0.0, min=0.0, max=60.0),)

    def apply(self, rgb, p, inputs, ctx, state=None):
        time.sleep(p.seconds)
        return rgb


class TestFlaky(ColorNode):
    """Fail the first try of each frame (a marker file per frame in ``folder``)."""

    op = "test_flaky"
    params = (String("folder", ""),)

    def apply(self, rgb, p, inputs, ctx, state=None):
        marker = os.path.join(p.folder, f"tried.{ctx.frame}")
        if not os.path.exists(marker):
            open(marker, "w").close()
            raise RuntimeError(f"first try of frame {ctx.frame} fails")
        return rgb


NODES = (TestSleep, TestFlaky)


def register_nodes():
    """Register :data:`NODES` in this process (a worker, or a test's subprocess)."""
    for cls in NODES:
        register(cls)


def dask_setup(worker):  # the Dask preload hook, run in each worker as it starts
    register_nodes()
