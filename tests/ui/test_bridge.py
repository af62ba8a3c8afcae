"""The session worker bridge: one owner thread, ordered commands, coalesced wake-ups."""

from __future__ import annotations

import threading
import time

from dmp_teach.errors import InvalidTransition
from dmp_teach.ui.bridge import SessionBridge


class TinySession:
    """Records which thread ran each trigger."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, int]] = []
        self.state = "idle"

    def go(self, n: int) -> None:
        self.calls.append((f"go{n}", threading.get_ident()))
        self.state = f"s{n}"

    def refuse(self) -> None:
        raise InvalidTransition("No demonstration is being recorded: first start demonstration")

    def crash(self) -> None:
        raise ZeroDivisionError("bug")


def _view(session: TinySession, busy: bool) -> tuple[str, bool]:
    return (session.state, busy)


def _start(bridge: SessionBridge) -> threading.Thread:
    thread = threading.Thread(target=bridge.run, daemon=True)
    thread.start()
    return thread


def _wait_idle(bridge: SessionBridge, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not bridge.idle and time.monotonic() < end:
        time.sleep(0.005)
    time.sleep(0.02)


def test_commands_run_in_order_in_one_thread_and_wakes_coalesce() -> None:
    session = TinySession()
    bridge: SessionBridge[TinySession, tuple[str, bool]] = SessionBridge(session, _view)
    wakes = []
    bridge.set_wake(lambda: wakes.append(1))
    thread = _start(bridge)
    for n in range(20):
        bridge.submit("go", n=n)
    _wait_idle(bridge)
    # nobody drained the mailbox: one wake-up for the whole burst
    assert len(wakes) == 1
    update = bridge.take()
    assert update.view == ("s19", False)
    assert [c[0] for c in session.calls] == [f"go{n}" for n in range(20)]
    assert {c[1] for c in session.calls} == {thread.ident}
    assert thread.ident != threading.get_ident()
    # after draining, the next news wakes again
    bridge.submit("go", n=99)
    _wait_idle(bridge)
    assert len(wakes) == 2
    bridge.stop()
    assert bridge.wait_stopped(2.0)


def test_errors_become_notices_and_the_worker_goes_on() -> None:
    session = TinySession()
    bridge: SessionBridge[TinySession, tuple[str, bool]] = SessionBridge(session, _view)
    _start(bridge)
    bridge.submit("refuse")
    bridge.submit("crash")
    bridge.submit("go", n=1)
    _wait_idle(bridge)
    update = bridge.take()
    # a refused trigger comes by name, for the UI to word its reason; a bug as a notice
    assert update.refused == ["refuse"]
    texts = [n.text for n in update.notices]
    assert len(texts) == 1 and "ZeroDivisionError" in texts[0] and "crash" in texts[0]
    assert all(n.severity == "error" for n in update.notices)
    assert update.view == ("s1", False)
    bridge.stop()
    assert bridge.wait_stopped(2.0)


def test_call_returns_value_as_reply() -> None:
    session = TinySession()
    bridge: SessionBridge[TinySession, tuple[str, bool]] = SessionBridge(session, _view)
    _start(bridge)
    got = []
    bridge.call(lambda s: s.state + "!", got.append)
    _wait_idle(bridge)
    for reply in bridge.take().replies:
        reply.on_done(reply.value)
    assert got == ["idle!"]
    bridge.stop()
    assert bridge.wait_stopped(2.0)


def test_busy_while_a_command_runs() -> None:
    gate = threading.Event()
    session = TinySession()
    bridge: SessionBridge[TinySession, tuple[str, bool]] = SessionBridge(session, _view)
    _start(bridge)
    bridge.call(lambda s: gate.wait(5.0))
    time.sleep(0.2)
    assert not bridge.idle
    assert bridge.take().view == ("idle", True)
    gate.set()
    _wait_idle(bridge)
    assert bridge.take().view == ("idle", False)
    bridge.stop()
    assert bridge.wait_stopped(2.0)


def test_a_probe_mails_a_view_only_when_its_value_changed_and_never_looks_busy() -> None:
    """What a real arm's poll uses (ui/arm_watch.py): a probe that reads the same twice mails
    nothing the second time; a changed value mails one view, not marked busy."""
    session = TinySession()
    bridge: SessionBridge[TinySession, tuple[str, bool]] = SessionBridge(session, _view)
    thread = _start(bridge)
    _wait_idle(bridge)
    bridge.take()  # the first view
    reading = ["ok"]
    bridge.refresh_if_changed(lambda s: reading[0])
    _wait_idle(bridge)
    assert bridge.take().view == ("idle", False)  # the first probe: a change from nothing
    bridge.refresh_if_changed(lambda s: reading[0])
    _wait_idle(bridge)
    assert bridge.take().view is None  # unchanged: nothing mailed
    reading[0] = "fault"
    session.state = "s-fault"  # what the view would now show
    bridge.refresh_if_changed(lambda s: reading[0])
    _wait_idle(bridge)
    assert bridge.take().view == ("s-fault", False)
    bridge.refresh_if_changed(lambda s: 1 / 0)  # a failing probe: logged, the worker goes on
    bridge.submit("go", n=1)
    _wait_idle(bridge)
    assert bridge.take().view == ("s1", False)
    bridge.stop()
    thread.join(5)
