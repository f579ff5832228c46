"""The live view next to a running executor: a bridge node on it, the server in a thread."""

from __future__ import annotations

from typing import Any, Callable

from rob1a_bringup.view.live_feed import LiveFeed
from rob1a_bringup.view.server_address import DEFAULT_HOST, DEFAULT_PORT

__all__ = ["start_live_view"]


def start_live_view(context: Any, executor: Any, host: str = DEFAULT_HOST,
                    port: int = DEFAULT_PORT) -> tuple[str, Callable[[], None]]:
    """Serve the live view of the stack on ``context``'s domain; returns (URL, stop).

    The bridge node is added to ``executor`` (the caller keeps spinning it); the web server
    runs in a background thread. ``stop()`` stops the server and removes and destroys the
    node. Raises ``ViewError`` when the port cannot be had.
    """
    from rob1a_bringup.view.ros_bridge import ViewBridgeNode
    from rob1a_bringup.view.view_server import ViewServer

    feed = LiveFeed()
    server = ViewServer(feed, host, port)   # binds now: a port in use fails before any node exists
    node = ViewBridgeNode(feed, context=context)
    executor.add_node(node)
    url = server.start()

    def stop() -> None:
        server.stop()
        try:
            executor.remove_node(node)
        except Exception:  # the executor may be shut down already
            pass
        node.destroy_node()

    return url, stop
