"""When a lockstep recorder may acknowledge the sim's first tick, so the bag holds the run from it.

Until the recorder answers, the sim keeps re-sending tick 0 with its data; whatever the
start-up order of the processes, the run starts only once nothing would be missed. Pure: the
node gathers the facts from its graph and subscriptions.
"""

from __future__ import annotations

from typing import Collection, Mapping, Sequence

__all__ = ["SETTLE_TIME", "START_REPORT_AFTER", "start_blockers"]

SETTLE_TIME = 0.1
"""Wall seconds without a new subscription before a lockstep recorder acknowledges the first tick."""

START_REPORT_AFTER = 15.0
"""Wall seconds of waiting for the start after which the recorder says, once, what it waits
for (a start-up normally takes well under a second in one process, a few across processes)."""


def start_blockers(*, announced: Sequence[str], subscribed: Mapping[str, int], recorded: Mapping[str, int],
                   held: Collection[str], settled_for: float, nodes_waiting: str = "",
                   published: Collection[str] | None = None) -> list[str]:
    """What keeps the first tick from being acknowledged, each as a short phrase (empty: ready).

    ``announced``: the wanted topics the tick's manifest names; ``subscribed``: the
    recorder's subscriptions, topic -> matched publishers; ``recorded``: messages in the bag
    per topic; ``held``: topics with messages waiting for the first ``/clock``;
    ``settled_for``: seconds since the last new subscription; ``nodes_waiting``: what an
    awaited node still lacks ("" when every one is in the graph with all it publishes
    subscribed); ``published``: the topics that have a publisher in the graph now (None:
    every subscribed one).

    Every announced topic must be subscribed and have its first message recorded (or held):
    a subscription matched on this side may not be matched by the publisher yet. A
    subscription waits for its match only while its topic has a publisher in the graph: one
    made to a publisher that has gone since (a node of an earlier run that was killed, say)
    would otherwise hold the start for ever.
    """
    blockers = [f"{topic} not subscribed" for topic in announced if topic not in subscribed]
    blockers += [f"{topic} not matched" for topic, count in subscribed.items()
                 if count == 0 and (topic in announced or published is None or topic in published)]
    blockers += [f"no {topic} message yet" for topic in announced
                 if topic in subscribed and recorded.get(topic, 0) == 0 and topic not in held]
    if settled_for < SETTLE_TIME:
        blockers.append("a subscription is new")
    if nodes_waiting:
        blockers.append(nodes_waiting)
    return blockers
