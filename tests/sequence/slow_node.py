"""Test nodes for the cluster tests, registered in the test process and (as a Dask preload) in
every worker, including workers restarted after a kill.

- ``test_sleep``: the identity, after ``seconds`` of sleep (a frame long enough to kill a worker
  in the middle of it).
- ``test_flaky``: the identity, except that the first try of each frame raises RuntimeError (it
  leaves a marker file in ``folder``), as a lost connection or a bug would.
"""

import os
import time

from trinodes.engine import ColorNode, Float, String, register


@register
class TestSleep(ColorNode):
    """Pass colour through after sleeping ``seconds``."""

    op = "test_sleep"
    params = (Float("seconds", 0.0, min=0.0, max=60.0),)

    def apply(self, rgb, p, inputs, ctx, state=None):
        time.sleep(p.seconds)
        return rgb


@register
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


def dask_setup(worker):  # a Dask preload hook: importing the module registered the nodes
    pass
