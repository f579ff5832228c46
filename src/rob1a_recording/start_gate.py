"""When a lockstep recorder may acknowledge the sim's first tick, so the bag holds the run from it.

Until the recorder answers, the sim keeps re-sending tick 0 with its data; whatever the
start-up order of the processes, the run starts only once nothing would be missed. Pure: the
node gathers the facts from its graph and subscriptions.
"""

from __future__ import annotations

from typing import Collection, Mapping, Sequence

__all__ = ["SETTLE_TIME", "ready_to_start"]

SETTLE_TIME = 0.1
"""Wall seconds without a new subscription before a lockstep recorder acknowledges the first tick."""


def ready_to_start(*, announced: Sequence[str], subscribed: Mapping[str, int], recorded: Mapping[str, int],
                   held: Collection[str], settled_for: float, nodes_ready: bool) -> bool:
    """True when the first tick may be acknowledged.

    ``announced``: the wanted topics the tick's manifest names; ``subscribed``: the
    recorder's subscriptions, topic -> matched publishers; ``recorded``: messages in the bag
    per topic; ``held``: topics with messages waiting for the first ``/clock``;
    ``settled_for``: seconds since the last new subscription; ``nodes_ready``: every awaited
    node is in the graph with all it publishes subscribed.

    Every announced topic must be subscribed and have its first message recorded (or held):
    a subscription matched on this side may not be matched by the publisher yet.
    """
    return (all(topic in subscribed for topic in announced)
            and all(count > 0 for count in subscribed.values())
            and all(recorded.get(topic, 0) > 0 or topic in held for topic in announced)
            and settled_for >= SETTLE_TIME
            and nodes_ready)
