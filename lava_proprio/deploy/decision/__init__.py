"""The Decision: per-trial output spike counts, the current class and the early flag.

* :mod:`.state` - :class:`DecisionState` and :func:`decide_batch`, the numpy rule
  shared by the batch API and the Lava process;
* :mod:`.process` / :mod:`.models` - the :class:`Decision` Lava Process and its
  ProcessModel (loaded on first use: importing Lava takes a while).
"""

from lava_proprio.deploy.decision.state import (HISTORY_FIELDS, STATUS_FIELDS, DecisionState,
                                                 decide_batch, leading)

__all__ = ["Decision", "DecisionState", "HISTORY_FIELDS", "STATUS_FIELDS", "decide_batch", "leading"]


def __getattr__(name):
    if name == "Decision":
        from lava_proprio.deploy.decision import models  # noqa: F401  registers the ProcessModel
        from lava_proprio.deploy.decision.process import Decision

        return Decision
    raise AttributeError(f"module 'lava_proprio.deploy.decision' has no attribute {name!r}")
