"""The line on stderr while numba compiles (``planner._notice``): printed once when a
compilation outlasts the listener's delay, never for a call that compiles nothing."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from numba.core import event

from planner import _notice


@pytest.fixture
def alone():
    """The process's own listener (installed by ``planner._kernels``) off during a test, so that
    only the test's listener can print."""
    own = _notice._installed
    if own is not None:
        event.unregister("numba:compile", own)
    yield
    if own is not None:
        event.register("numba:compile", own)


def test_notice_is_printed_once_while_a_compilation_outlasts_the_delay(capsys, alone):
    listener = _notice.CompileNotice(after=0.001)  # [s]: any real compilation lasts longer
    event.register("numba:compile", listener)
    try:

        @njit(cache=False)
        def first(a):  # pragma: no cover - compiled
            s = 0.0
            for k in range(a.size):
                s += np.sqrt(abs(a[k])) * k
            return s

        @njit(cache=False)
        def second(a):  # pragma: no cover - compiled
            return np.cumsum(a)[-1]

        assert first(np.arange(5.0)) == sum(np.sqrt(k) * k for k in range(5))
        assert second(np.arange(5.0)) == 10.0
        first(np.arange(3.0))  # compiled already: no compilation, no line
    finally:
        event.unregister("numba:compile", listener)
    err = capsys.readouterr().err
    assert err.count(_notice.MESSAGE) == 1
    assert listener.printed and listener.depth == 0 and listener.timer is None


def test_no_notice_for_a_compilation_shorter_than_the_delay(capsys, alone):
    listener = _notice.CompileNotice(after=60.0)  # [s]
    event.register("numba:compile", listener)
    try:

        @njit(cache=False)
        def small(x):  # pragma: no cover - compiled
            return x + 1

        assert small(1) == 2
    finally:
        event.unregister("numba:compile", listener)
    assert _notice.MESSAGE not in capsys.readouterr().err
    assert not listener.printed


def test_the_kernels_install_one_listener():
    import planner._kernels  # noqa: F401  (installs it on import)

    assert _notice.install() is _notice.install()
    assert _notice.install().after == _notice.NOTICE_AFTER
