"""rob1a's pytest plugin, registered by installing rob1a (entry point ``pytest11``).

At start-up every pytest process that runs tests (each pytest-xdist worker) claims a ROS
domain id of its own (:mod:`rob1a_interfaces.ros.domain`; never the exported
``ROS_DOMAIN_ID``, never one another rob1a run or test session holds) and uses
localhost-only discovery, before your test modules import rclpy; subprocesses of the tests
inherit that domain. So ``pytest -n 2`` runs tests side by side that never hear each other.

Fixtures (docs/testing.md):

- ``rob1a_domain``: the domain id of this pytest process.
- ``ros_context``: a fresh, initialised rclpy ``Context`` in that domain, shut down after the test.
- ``rob1a_sim``: a factory, ``rob1a_sim(scene="basic", seed=1)``: a ``SimNode`` in fast
  lockstep with a driver you step tick by tick (:class:`rob1a_bringup.testing.harness.SimHarness`).
- ``rob1a_stack``: a factory, ``rob1a_stack(scene=..., scenario=... | controller=MyNode)``:
  sim, filters and control (or your node) in the test's context
  (:class:`rob1a_bringup.testing.harness.StackHarness`); ``.run_to_end()`` returns an Outcome.

Every wait is bounded and fails the test with what it waited for (``WaitTimeout``).
``-p no:rob1a`` switches the plugin off.
"""

from __future__ import annotations

import gc
import os
from typing import Any, Callable, Iterator, Protocol, TypeVar

import pytest

__all__ = ["ros_context", "rob1a_domain", "rob1a_sim", "rob1a_stack"]

_CLAIM: list[Any] = []


class _Closes(Protocol):
    """A harness (SimHarness, StackHarness): closed after the test."""

    def close(self) -> None: ...


_Harness = TypeVar("_Harness", bound=_Closes)


def _runs_tests(config: pytest.Config) -> bool:
    """False for the pytest-xdist controller (its workers run the tests and claim their own)."""
    if hasattr(config, "workerinput"):
        return True
    try:
        return not config.getoption("numprocesses")
    except ValueError:  # pytest-xdist not installed
        return True


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config: pytest.Config) -> None:
    """Claim this process's ROS domain and isolate discovery before any test module imports rclpy."""
    if not _runs_tests(config):
        return
    from rob1a_interfaces.ros.domain import DomainError, process_domain, use_localhost_discovery

    try:
        claim = process_domain(use_exported=False)
    except DomainError as exc:
        raise pytest.UsageError(f"rob1a: {exc}") from None
    claim.pass_to(os.environ)
    use_localhost_discovery()
    _CLAIM.append(claim)


def pytest_report_header(config: pytest.Config) -> str | None:
    if _CLAIM:
        return f"rob1a: ROS domain {_CLAIM[0].domain_id} (claimed for this session), localhost-only discovery"
    return None


@pytest.fixture(scope="session")
def rob1a_domain() -> int:
    """The ROS domain id this pytest process claimed (each xdist worker has its own)."""
    if not _CLAIM:
        from rob1a_interfaces.ros.domain import process_domain

        _CLAIM.append(process_domain(use_exported=False))
    return _CLAIM[0].domain_id


@pytest.fixture
def ros_context(rob1a_domain: int) -> Iterator[Any]:
    """A fresh, initialised rclpy Context in this session's domain, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=rob1a_domain)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
        # A node the test did not destroy keeps its context's DDS participant, so it stays
        # in the domain's graph for the tests after (a second /sim makes their runs void):
        # nodes live in reference cycles (their callbacks are their bound methods), and the
        # collector frees the unreferenced ones now, with their participant.
        gc.collect()


def _harnesses(harness_class: Callable[..., _Harness], ros_context: Any) -> Iterator[Callable[..., _Harness]]:
    """A fixture's factory: ``make(**kwargs)`` builds ``harness_class(ros_context, **kwargs)``;
    every one made is closed after the test, the last made first."""
    made: list[_Harness] = []

    def make(**kwargs: Any) -> _Harness:
        harness = harness_class(ros_context, **kwargs)
        made.append(harness)
        return harness

    try:
        yield make
    finally:
        for harness in reversed(made):
            harness.close()


@pytest.fixture
def rob1a_sim(ros_context: Any) -> Iterator[Callable[..., Any]]:
    """``rob1a_sim(scene="basic", seed=0, robot="", driver=True, params=None)``: a SimNode in
    fast lockstep in the test's context, with ``.driver`` (a LockstepDriver) to step it;
    every one made is closed after the test."""
    from rob1a_bringup.testing.harness import SimHarness

    yield from _harnesses(SimHarness, ros_context)


@pytest.fixture
def rob1a_stack(ros_context: Any) -> Iterator[Callable[..., Any]]:
    """``rob1a_stack(scene=..., scenario=... or controller=NodeClass, seed=0, robot=None,
    controller_params=None, params=None, max_time=600.0)``: sim, filters and control (or
    your node) in the test's context; every one made is closed after the test."""
    from rob1a_bringup.testing.harness import StackHarness

    yield from _harnesses(StackHarness, ros_context)
