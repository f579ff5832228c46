"""The live view inside a run's own process (``rob1a run --view``) hears every tick.

A closed run's ticks go round in-process (local_delivery): a DDS reader in that process
fell behind (measured on a P3-DX run: 518 of 1046 true poses, up to 2.45 sim s late). The
view's bridge reads from the run's in-process queue there, so it gets each true pose while
its tick is the sim's current one."""

from __future__ import annotations

import pytest

from rob1a_bringup.controllers.scenario import ScenarioController
from rob1a_bringup.run.pipeline import run
from rob1a_bringup.run.request import RunRequest
from rob1a_bringup.view.live_feed import LiveFeed
from rob1a_interfaces.ros.serialized import header_stamp_ns

pytestmark = pytest.mark.ros


class CountingFeed(LiveFeed):
    """A LiveFeed that notes the stamp of every true pose its bridge hands it."""

    def __init__(self) -> None:
        super().__init__()
        self.poses: list[int] = []

    def inbox(self, topic, decode, *, keep_all=False):
        inbox = super().inbox(topic, decode, keep_all=keep_all)
        if not topic.endswith("ground_truth"):
            return inbox
        feed = self

        class Noting(list):
            def append(self, data):
                feed.poses.append(header_stamp_ns(data))
                inbox.append(data)
        return Noting()


def test_the_view_in_the_runs_process_hears_every_true_pose(tmp_path):
    from rob1a_bringup.view.ros_bridge import ViewBridgeNode

    feed = CountingFeed()

    def attach(context, executor):
        node = ViewBridgeNode(feed, context=context)
        executor.add_node(node)

        def stop() -> None:
            executor.remove_node(node)
            node.destroy_node()
        return stop

    request = RunRequest(scene="p3dx_arena", controller=ScenarioController("p3dx_wall_follow"), seed=1, max_time=20.0,
                         out=tmp_path / "run")
    finished = run(request, attach=attach)
    ticks = (tmp_path / "run" / "trajectory.csv").read_text().count("\n") - 1
    assert finished.outcome.sim_time == pytest.approx(20.0) and ticks >= 400
    # Every tick's pose, once each, in order (the sim re-sends tick 0 while the nodes join).
    poses = sorted(set(feed.poses))
    assert poses == feed.poses[-len(poses):] and len(poses) >= ticks
    assert poses[:3] == [0, 50_000_000, 100_000_000]
