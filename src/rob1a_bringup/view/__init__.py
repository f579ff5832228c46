"""The live web view of a running stack and the replay of recorded runs (``rob1a view``).

Pure parts (no rclpy, no aiohttp): :mod:`.view_state` (messages folded into what the page
draws), :mod:`.live_feed` (that state shared between threads), :mod:`.bag_replay` (a bag
on a timeline). Around them: :mod:`.ros_bridge` (the rclpy node that feeds the live
state), :mod:`.web_app` and :mod:`.view_server` (aiohttp, a websocket per tab),
:mod:`.live_view` (:func:`start_live_view`, for a run in this process); its command
line is :mod:`rob1a_bringup.cli.view`. ``ViewServer`` and ``start_live_view`` are imported on first use, so
``import rob1a_bringup.view`` loads neither aiohttp nor rclpy. See docs/view.md.
"""

from typing import TYPE_CHECKING, Any

from rob1a_bringup.view.bag_replay import ReplayError, ReplaySession, ReplayTimeline
from rob1a_bringup.view.live_feed import LiveFeed, LiveSession
from rob1a_bringup.view.server_address import DEFAULT_HOST, DEFAULT_PORT, ViewError
from rob1a_bringup.view.view_state import ClientCursor, Pose, ViewState

if TYPE_CHECKING:
    from rob1a_bringup.view.live_view import start_live_view
    from rob1a_bringup.view.view_server import ViewServer

__all__ = [
    "ClientCursor", "DEFAULT_HOST", "DEFAULT_PORT", "LiveFeed", "LiveSession", "Pose", "ReplayError",
    "ReplaySession", "ReplayTimeline", "ViewError", "ViewServer", "ViewState", "start_live_view",
]


def __getattr__(name: str) -> Any:
    if name == "ViewServer":
        from rob1a_bringup.view.view_server import ViewServer
        return ViewServer
    if name == "start_live_view":
        from rob1a_bringup.view.live_view import start_live_view
        return start_live_view
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
